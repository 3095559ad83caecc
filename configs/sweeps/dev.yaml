# The search's development split: BaMSOO variants against the current default, SOO and DIRECT-L, paired per
# (object, rim point, seed). Tune only on these two objects and seeds 0-2; the other objects are held out.
#   nice -n 5 quatgrasp sweep configs/sweeps/dev.yaml --out runs --jobs 2   # -> runs/dev/, re-run to resume
# 2 objects x 7 variants x 3 seeds = 42 runs; every run has 5 rim points at 300 simulated grasps, screened,
# with the default answer stage (candidates raced under perturbation) and 50 fresh trials of the
# recommended grasp. The results and the paired comparison are in docs/search.md.
name: dev
base:
  - ../goblet_tall.yaml
  - ../pan_medium.yaml
matrix:
  optimizer:
    - {label: bamsoo, method: bamsoo}
    - {label: ml-length, method: bamsoo, options.kappa_grid: [10, 40, 160, 640]}
    - {label: rank-ml-length, method: bamsoo, options.warp: rank, options.kappa_grid: [10, 40, 160, 640]}
    - {label: rank, method: bamsoo, options.warp: rank}
    - {label: ml-length-local, method: bamsoo, options.kappa_grid: [10, 40, 160, 640], options.local_every: 2}
    - {label: soo, method: soo}
    - {label: direct, method: direct}
  optimizer.seed: [0, 1, 2]
set:
  optimizer.budget: 300
  rim_points.count: 5
