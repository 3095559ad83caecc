# A second, fresh test split: the study's six test objects at rim points nobody has searched before
# (rim_points.seed 2) and optimiser seeds 6-8, judged against yardsticks of their own. It exists to check
# the verdict of configs/sweeps/heldout.yaml, whose split had been looked at five times, on a split looked
# at once, with the defaults as they were frozen (nothing was tuned on it). Five methods: quatgrasp's
# BaMSOO, the paper's configuration, and the three peers that came closest on the first split (soo,
# random, tpe); DIRECT-L and CMA-ES, far behind there, are left out to halve the machine time.
# 6 objects x 5 methods x 3 seeds = 90 runs, 450 searches. docs/study.md says what it found:
#   quatgrasp best-known configs/sweeps/confirm.yaml --grid 5000 --refine 300 --robust 20 \
#       --out docs/study/confirm/best_known.json
#   quatgrasp sweep configs/sweeps/confirm.yaml --out runs          # -> runs/confirm/, re-run to resume
#   quatgrasp study runs/confirm --best-known docs/study/confirm/best_known.json --out docs/study/confirm
name: confirm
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
    - {label: paper, method: bamsoo, guide: none, screen: false, options.domain: s3, options.split: octree,
       options.kernel: chart}
    - {label: soo, method: soo}
    - {label: random, method: random}
    - {label: tpe, method: tpe}
  optimizer.seed: [6, 7, 8]
set:
  optimizer.budget: 300
  rim_points.count: 5
  rim_points.seed: 2
  gripper.preset: par
