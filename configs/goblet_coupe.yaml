# Bundled object 'goblet_coupe' with the paper's defaults (SDH PAR, 5 rim points, BaMSOO, 300 evaluations each).
name: goblet_coupe
object:
  mesh: ../models/objects/goblet_coupe.stl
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
