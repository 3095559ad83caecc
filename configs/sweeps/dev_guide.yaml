# The kinematic guide on the development split: its settings against the unguided searches, per (object, rim
# point, seed). The four development objects at the rim points of seed 1, optimiser seeds 0-2, budget 300,
# the answer stage off (only the search is measured): 4 objects x 5 variants x 3 seeds = 60 runs, 300 searches.
#   quatgrasp sweep configs/sweeps/dev_guide.yaml --out runs --jobs 2     # -> runs/dev_guide/
#   quatgrasp study runs/dev_guide --no-yardsticks --base bamsoo --out runs/dev_guide/study
name: dev_guide
base:
  - ../goblet_tall.yaml
  - ../pan_medium.yaml
  - ../dev/mug_slim.yaml
  - ../dev/pan_deep.yaml
matrix:
  optimizer:
    - {label: bamsoo, method: bamsoo}
    - {label: bamsoo-p15, method: bamsoo, guide_options.patience: 15}
    - {label: bamsoo-a2, method: bamsoo, guide_options.accept_above: 2.0}
    - {label: bamsoo-unguided, method: bamsoo, guide: none}
    - {label: random-unguided, method: random, guide: none}
  optimizer.seed: [0, 1, 2]
set:
  optimizer.budget: 300
  rim_points.count: 5
  rim_points.seed: 1
  robustness.trials: 0
