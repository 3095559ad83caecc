# A fourth, fresh test split: the study's six test objects at rim points nobody has searched before
# (rim_points.seed 4) and optimiser seeds 12-14, judged against yardsticks of their own, made before any run
# of it. heldout.yaml, confirm.yaml and third.yaml have all been looked at; the next search change tuned on the
# development split is judged here. Same five methods as confirm.yaml.
# 6 objects x 5 methods x 3 seeds = 90 runs, 450 searches:
#   quatgrasp best-known configs/sweeps/fourth.yaml --grid 5000 --refine 300 --robust 20 \
#       --out docs/study/fourth/best_known.json
#   quatgrasp sweep configs/sweeps/fourth.yaml --out runs           # -> runs/fourth/, re-run to resume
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
    - {label: paper, method: bamsoo, screen: false, options.domain: s3, options.split: octree,
       options.kernel: chart}
    - {label: soo, method: soo}
    - {label: random, method: random}
    - {label: tpe, method: tpe}
  optimizer.seed: [12, 13, 14]
set:
  optimizer.budget: 300
  rim_points.count: 5
  rim_points.seed: 4
  gripper.preset: par
