# The main job: the paper's set-up on a bundled goblet (Schunk SDH in its parallel "PAR" preset, five
# points near the rim, BaMSOO with 300 simulated grasps per point).
#   quatgrasp validate configs/example.yaml     # check it, preview the rim points
#   quatgrasp run configs/example.yaml          # run it; the last line printed is the run folder
# Paths are relative to this file. Override any key: --set optimizer.budget=50
name: example
object:
  mesh: ../models/objects/goblet_tall.stl
  scale: 1.0          # file units -> metres
  up_axis: z
  friction: 0.8
rim_points:
  count: 5
  seed: 0
  kinds: [lip, boundary]
gripper:
  model: sdh
  preset: par
  approach: 0.0       # metres of approach along the palm normal; 0 is the paper's fixed pose
optimizer:
  method: bamsoo
  budget: 300         # simulated grasps per rim point
  seed: 0
  options:
    domain: so3       # every rotation once; "s3" is the paper's double cover
