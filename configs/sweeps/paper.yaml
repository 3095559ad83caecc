# The paper's study (its Figure 2): goblets and pans, five points near each rim, 300 simulated grasps per
# point with the Schunk SDH in its parallel "PAR" preset, and every method at the same budget, three seeds:
#   bamsoo  quatgrasp's defaults (SO(3) domain, quaternion kernel)
#   paper   the paper's configuration: BaMSOO on the full S^3, octree splits, GP on the chart angles,
#           unscreened as published
#   soo, direct, random   the peers of its own family; tpe, cmaes   the ones a robotics user would pick
# Every method but the paper's screens initial collisions (they cost no budget).
# 6 objects x 7 variants x 3 seeds = 126 runs, 630 rim points, 189,000 simulated grasps.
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
    - {label: paper, method: bamsoo, screen: false, options.domain: s3, options.split: octree,
       options.kernel: chart}
    - {label: soo, method: soo}
    - {label: direct, method: direct}
    - {label: random, method: random}
    - {label: tpe, method: tpe}
    - {label: cmaes, method: cmaes}
  optimizer.seed: [0, 1, 2]
set:
  optimizer.budget: 300
  rim_points.count: 5
  gripper.preset: par
