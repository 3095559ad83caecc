# Development object 'mug_slim' (models/objects/dev/, not bundled): for tuning the search only, never for judging it.
name: mug_slim
object:
  mesh: ../../models/objects/dev/mug_slim.stl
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
