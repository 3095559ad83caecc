# Screening on and off: orientations whose open hand already collides cost no budget when screened.
# The example goblet and the three pans (where most random orientations collide), BaMSOO and random search,
# 300 simulated grasps per rim point, three seeds; the robustness study is off (it does not depend on it).
#   quatgrasp sweep configs/sweeps/screening.yaml --out runs     # -> runs/screening/, re-run to resume
# 4 objects x 2 methods x 2 x 3 seeds = 48 runs, 240 rim points.
name: screening
base:
  - ../example.yaml
  - ../pan_small.yaml
  - ../pan_medium.yaml
  - ../pan_large.yaml
matrix:
  optimizer.method: [bamsoo, random]
  optimizer.screen: [true, false]
  optimizer.seed: [0, 1, 2]
set:
  optimizer.budget: 300
  rim_points.count: 5
  robustness.trials: 0
