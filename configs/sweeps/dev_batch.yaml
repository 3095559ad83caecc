# The development split again, for the batch size and the answer stage: BaMSOO asking 1, 2 or 4
# orientations at a time, and random search, paired per (object, rim point, seed). Tune only on these two
# objects and seeds 0-2; the other objects are held out.
#   nice -n 5 quatgrasp sweep configs/sweeps/dev_batch.yaml --out runs --jobs 2   # -> runs/dev_batch/
# 2 objects x 4 variants x 3 seeds = 24 runs; every run has 5 rim points at 300 simulated grasps, screened,
# with the default answer stage. The results are in docs/performance.md ("Batches on the grasp objective").
name: dev_batch
base:
  - ../goblet_tall.yaml
  - ../pan_medium.yaml
matrix:
  optimizer:
    - {label: bamsoo, method: bamsoo}
    - {label: bamsoo-b2, method: bamsoo, batch: 2}
    - {label: bamsoo-b4, method: bamsoo, batch: 4}
    - {label: random, method: random}
  optimizer.seed: [0, 1, 2]
set:
  optimizer.budget: 300
  rim_points.count: 5
