# The unguided peers of the fourth test split (fourth.yaml) at 300 simulated grasps, seeds 12-14: the
# paper's configuration and SOO, DIRECT-L, TPE and CMA-ES without the kinematic guide, which the default
# search must be ahead of. It bears the sweep name `fourth`, and its runs are the same runs as fourth.yaml's
# (same folders, same resolved configs), so the full sweep resumes from it: 6 x 5 x 3 = 90 runs.
#   quatgrasp sweep configs/sweeps/fourth_peers.yaml --out runs        # -> runs/fourth/
#   quatgrasp study runs/fourth --best-known docs/study/fourth/best_known.json --out docs/study/fourth
name: fourth
base:
  - ../goblet_balloon.yaml
  - ../goblet_coupe.yaml
  - ../pan_small.yaml
  - ../pan_large.yaml
  - ../mug.yaml
  - ../bowl.yaml
matrix:
  optimizer:
    - {label: paper, method: bamsoo, guide: none, screen: false, options.domain: s3, options.split: octree,
       options.kernel: chart}
    - {label: soo-unguided, method: soo, guide: none}
    - {label: direct-unguided, method: direct, guide: none}
    - {label: tpe-unguided, method: tpe, guide: none}
    - {label: cmaes-unguided, method: cmaes, guide: none}
  optimizer.budget: [300]
  optimizer.seed: [12, 13, 14]
set:
  rim_points.count: 5
  rim_points.seed: 4
  gripper.preset: par
