# The study: the test split, judged once the defaults are frozen. Nothing here was used to tune anything:
# the development split (configs/sweeps/dev.yaml: goblet_tall and pan_medium, rim points of seed 0,
# optimiser seeds 0-2) is where the options were chosen. Here: the other six bundled objects, five new rim
# points each (rim_points.seed 1), optimiser seeds 3-5, 300 simulated grasps per point with the Schunk SDH
# in its parallel "PAR" preset, and every method at the same budget:
#   bamsoo  quatgrasp's defaults (SO(3) domain, quaternion kernel, screening)
#   paper   the paper's configuration: BaMSOO on the full S^3, octree splits, GP on the chart angles,
#           unscreened as published
#   soo, direct, random   the peers of its own family; tpe, cmaes   the ones a robotics user would pick
# Every rim point's answer gets the default answer stage (up to 4 candidates raced under common perturbations,
# then 50 fresh trials of the recommended one), as for any run, and every method but `paper` the default
# kinematic guide. The report in docs/study/ was made at results version 2, before the guide and the race.
# 6 objects x 7 methods x 3 seeds = 126 runs, 630 searches, 189,000 simulated grasps. docs/study.md says how
# the runs are judged; `make study` makes the yardsticks first (quatgrasp best-known), then this sweep:
#   quatgrasp sweep configs/sweeps/heldout.yaml --out runs        # -> runs/heldout/, re-run to resume
#   quatgrasp study runs/heldout --best-known docs/study/best_known.json --out docs/study
name: heldout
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
    - {label: direct, method: direct}
    - {label: random, method: random}
    - {label: tpe, method: tpe}
    - {label: cmaes, method: cmaes}
  optimizer.seed: [3, 4, 5]
set:
  optimizer.budget: 300
  rim_points.count: 5
  rim_points.seed: 1
  gripper.preset: par
