# Bundled object 'goblet_balloon' with the paper's defaults (SDH PAR, 5 rim points, BaMSOO, 300 evaluations each).
name: goblet_balloon
object:
  mesh: ../models/objects/goblet_balloon.stl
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
