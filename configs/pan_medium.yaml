# Bundled object 'pan_medium' with the paper's defaults (SDH PAR, 5 rim points, BaMSOO, 300 evaluations each).
name: pan_medium
object:
  mesh: ../models/objects/pan_medium.stl
rim_points:
  count: 5
  seed: 0
gripper:
  model: sdh
  preset: par
optimizer:
  method: bamsoo
  budget: 300
  seed: 0
