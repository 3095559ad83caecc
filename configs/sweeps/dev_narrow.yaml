# Two development objects with narrow rim-grasp windows (a slim mug and a deep pan, models/objects/dev/),
# where the test split's shortfall (BaMSOO's rim grasps on the mug and the pans) can be looked for
# without looking at the test split. Robustness off: only the search is compared.
#   nice -n 5 quatgrasp sweep configs/sweeps/dev_narrow.yaml --out runs --jobs 2   # -> runs/dev_narrow/
# 2 objects x 2 rim-point seeds x 5 variants x 3 seeds = 60 runs of 5 rim points at 300 simulated grasps.
# The results are in docs/search.md ("The development split").
name: dev_narrow
base:
  - ../dev/mug_slim.yaml
  - ../dev/pan_deep.yaml
matrix:
  optimizer:
    - {label: bamsoo, method: bamsoo}
    - {label: bamsoo-x3, method: bamsoo, options.explore_every: 3}
    - {label: bamsoo-x6, method: bamsoo, options.explore_every: 6}
    - {label: soo, method: soo}
    - {label: random, method: random}
  optimizer.seed: [0, 1, 2]
  rim_points.seed: [0, 1]
set:
  optimizer.budget: 300
  rim_points.count: 5
  robustness.trials: 0
