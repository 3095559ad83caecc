# The development objects at other rim points (rim_points.seed 1 and 2), to look for the rim grasps that
# the test split's narrow windows cost BaMSOO, and to try `explore_every` (random rotations interleaved
# with the tree). Robustness off: only the search is compared. Tune only here; the test split is held out.
#   nice -n 5 quatgrasp sweep configs/sweeps/dev_hard.yaml --out runs --jobs 2   # -> runs/dev_hard/
# 2 objects x 2 rim-point seeds x 5 variants x 3 seeds = 60 runs of 5 rim points at 300 simulated grasps.
# The results are in docs/search.md ("Random rotations in the tree").
name: dev_hard
base:
  - ../goblet_tall.yaml
  - ../pan_medium.yaml
matrix:
  optimizer:
    - {label: bamsoo, method: bamsoo}
    - {label: bamsoo-x3, method: bamsoo, options.explore_every: 3}
    - {label: bamsoo-x6, method: bamsoo, options.explore_every: 6}
    - {label: soo, method: soo}
    - {label: random, method: random}
  optimizer.seed: [0, 1, 2]
  rim_points.seed: [1, 2]
set:
  optimizer.budget: 300
  rim_points.count: 5
  robustness.trials: 0
