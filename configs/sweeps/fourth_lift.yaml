# The kinematic guide's lift check on the fourth test split's pans (fourth.yaml): BaMSOO with
# `optimizer.guide: kinematic-lift` at 60 and 300 simulated grasps, seeds 12-14, beside the split's other
# runs. Only the pans: on the other test objects the weight's torque about every rim point is below the
# check's threshold, so their searches are the default's, bit for bit. It bears the sweep name `fourth`, so
# its runs join runs/fourth and are paired with the default's there: 2 objects x 2 budgets x 3 seeds = 12.
#   quatgrasp sweep configs/sweeps/fourth_lift.yaml --out runs        # -> runs/fourth/
#   quatgrasp study runs/fourth --best-known docs/study/fourth/best_known.json --out docs/study/fourth
name: fourth
base:
  - ../pan_small.yaml
  - ../pan_large.yaml
matrix:
  optimizer:
    - {label: bamsoo-lift, method: bamsoo, guide: kinematic-lift}
  optimizer.budget: [60, 300]
  optimizer.seed: [12, 13, 14]
set:
  rim_points.count: 5
  rim_points.seed: 4
  gripper.preset: par
