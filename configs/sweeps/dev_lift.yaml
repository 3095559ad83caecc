# The kinematic guide with and without its lift check (optimizer.guide: kinematic-lift), on the four
# development objects: does asking a pinch to hold the object's weight send the simulations to the rim
# grasps that lift, on the pans above all, without losing the goblet's and the mug's?
#   quatgrasp sweep configs/sweeps/dev_lift.yaml --out runs --jobs 2     # -> runs/dev_lift/
#   quatgrasp study runs/dev_lift --no-yardsticks --base bamsoo-lift --out runs/dev_lift/study
# 4 objects x 2 guides x 3 seeds = 24 runs of 5 rim points at 300 simulated grasps, with the answer stage.
# The results are in docs/kinematic.md ("Can the pinch lift the object?").
name: dev_lift
base:
  - ../goblet_tall.yaml
  - ../pan_medium.yaml
  - ../dev/mug_slim.yaml
  - ../dev/pan_deep.yaml
matrix:
  optimizer:
    - {label: bamsoo, method: bamsoo}
    - {label: bamsoo-lift, method: bamsoo, guide: kinematic-lift}
  optimizer.seed: [0, 1, 2]
set:
  optimizer.budget: 300
  rim_points.count: 5
