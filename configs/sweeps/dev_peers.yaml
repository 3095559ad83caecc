# BaMSOO against its closest peers on the development split, each with the default answer stage: does the
# development split show what the test split shows (BaMSOO level with or behind SOO, random search and TPE
# on the recommended grasp's local success)? The four development objects at the rim points of seed 1,
# optimiser seeds 0-2, budget 300: 4 objects x 4 methods x 3 seeds = 48 runs, 240 searches. Then three
# BaMSOO variants with trust regions on SO(3) (docs/search.md, "The options beyond the paper"), which were
# last measured with an older answer stage: 36 more runs.
#   nice -n 5 quatgrasp sweep configs/sweeps/dev_peers.yaml --out runs --jobs 2   # -> runs/dev_peers/
# The results are in docs/search.md ("The peers on the development split").
name: dev_peers
base:
  - ../goblet_tall.yaml
  - ../pan_medium.yaml
  - ../dev/mug_slim.yaml
  - ../dev/pan_deep.yaml
matrix:
  optimizer:
    - {label: bamsoo, method: bamsoo}
    - {label: soo, method: soo}
    - {label: random, method: random}
    - {label: tpe, method: tpe}
    - {label: bamsoo-tr2, method: bamsoo, options.local_every: 2}
    - {label: bamsoo-tr4, method: bamsoo, options.local_every: 4}
    - {label: bamsoo-ml-tr2, method: bamsoo, options.local_every: 2, options.kappa_grid: [10, 40, 160, 640]}
  optimizer.seed: [0, 1, 2]
set:
  optimizer.budget: 300
  rim_points.count: 5
  rim_points.seed: 1
