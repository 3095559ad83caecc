# The core of the fourth test split (fourth.yaml): the default search and random search, each with and
# without the kinematic guide, at 60 and 300 simulated grasps, seeds 12-14. It bears the sweep name
# `fourth`, and its runs are the same runs as fourth.yaml's (same folders, same resolved configs), so the
# full sweep resumes from it: 6 objects x 4 methods x 2 budgets x 3 seeds = 144 runs.
#   quatgrasp sweep configs/sweeps/fourth_core.yaml --out runs         # -> runs/fourth/
#   quatgrasp study runs/fourth --best-known docs/study/fourth/best_known.json --out docs/study/fourth
name: fourth
base:
  - ../goblet_balloon.yaml
  - ../goblet_coupe.yaml
  - ../pan_small.yaml
  - ../pan_large.yaml
  - ../mug.yaml
  - ../bowl.yaml
matrix:
  optimizer:
    - {label: bamsoo, method: bamsoo}
    - {label: bamsoo-unguided, method: bamsoo, guide: none}
    - {label: random, method: random}
    - {label: random-unguided, method: random, guide: none}
  optimizer.budget: [60, 300]
  optimizer.seed: [12, 13, 14]
set:
  rim_points.count: 5
  rim_points.seed: 4
  gripper.preset: par
