# Bundled object 'bowl' with the paper's defaults (SDH PAR, 5 rim points, BaMSOO, 300 evaluations each).
name: bowl
object:
  mesh: ../models/objects/bowl.stl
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
