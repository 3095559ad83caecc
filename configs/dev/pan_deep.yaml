# Development object 'pan_deep' (models/objects/dev/, not bundled): for tuning the search only, never for judging it.
name: pan_deep
object:
  mesh: ../../models/objects/dev/pan_deep.stl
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
