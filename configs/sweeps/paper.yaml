# The paper's study (its Figure 2): goblets and pans, five points near each rim, 300 simulated grasps per
# point with the Schunk SDH in its parallel "PAR" preset, and every method at the same budget, three seeds:
#   bamsoo  quatgrasp's defaults (SO(3) domain, quaternion kernel)
#   paper   the paper's configuration: BaMSOO on the full S^3, octree splits, GP on the chart angles
#   soo, direct, random   the peers BaMSOO must beat
# 6 objects x 5 variants x 3 seeds = 90 runs, 450 rim points, 135,000 grasps.
#   quatgrasp sweep configs/sweeps/paper.yaml              # -> runs/paper/, re-run to resume
#   quatgrasp report runs/paper
#   quatgrasp study runs/paper          # tables and plots against docs/study/best_known.json (`make study`)
name: paper
base:
  - ../goblet_tall.yaml
  - ../goblet_balloon.yaml
  - ../goblet_coupe.yaml
  - ../pan_small.yaml
  - ../pan_medium.yaml
  - ../pan_large.yaml
matrix:
  optimizer:
    - {label: bamsoo, method: bamsoo}
    - {label: paper, method: bamsoo, options.domain: s3, options.split: octree, options.kernel: chart}
    - {label: soo, method: soo}
    - {label: direct, method: direct}
    - {label: random, method: random}
  optimizer.seed: [0, 1, 2]
set:
  optimizer.budget: 300
  rim_points.count: 5
  gripper.preset: par
