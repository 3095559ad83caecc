# What a larger budget buys on the development split's narrow windows: BaMSOO, SOO and random search at 300
# and 600 simulated grasps per rim point, on the objects where the rim grasps are rarest (the two pans and the
# slim mug; rim points of seed 1, seeds 0-2; robustness off: only the search is measured). The study's rim-grasp
# criterion (95 % at 300) sits above the blind-sampling rate of these windows (docs/study.md, "What the unmet
# criteria would take"); this says how the methods scale with the budget.
#   nice -n 5 quatgrasp sweep configs/sweeps/dev_budget.yaml --out runs --jobs 2     # -> runs/dev_budget/
# 3 objects x 3 methods x 2 budgets x 3 seeds = 54 runs, 270 searches. Results in docs/search.md.
name: dev_budget
base:
  - ../pan_medium.yaml
  - ../dev/pan_deep.yaml
  - ../dev/mug_slim.yaml
matrix:
  optimizer:
    - {label: bamsoo, method: bamsoo}
    - {label: soo, method: soo}
    - {label: random, method: random}
  optimizer.budget: [300, 600]
  optimizer.seed: [0, 1, 2]
set:
  rim_points.count: 5
  rim_points.seed: 1
  robustness.trials: 0
