# A third, fresh test split: the study's six test objects at rim points nobody has searched before
# (rim_points.seed 3) and optimiser seeds 9-11, judged against yardsticks of their own, made before any run
# of it. configs/sweeps/heldout.yaml and confirm.yaml have both been looked at; a search change tuned on the
# development split is judged here. Same five methods as confirm.yaml.
# 6 objects x 5 methods x 3 seeds = 90 runs, 450 searches:
#   quatgrasp best-known configs/sweeps/third.yaml --grid 5000 --refine 300 --robust 20 \
#       --out docs/study/third/best_known.json
#   quatgrasp sweep configs/sweeps/third.yaml --out runs           # -> runs/third/, re-run to resume
#   quatgrasp study runs/third --best-known docs/study/third/best_known.json --out docs/study/third
name: third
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
  optimizer.seed: [9, 10, 11]
set:
  optimizer.budget: 300
  rim_points.count: 5
  rim_points.seed: 3
  gripper.preset: par
