# A small sweep for CI (a couple of minutes on two cores): two bundled goblets, three methods, a short
# budget. With a threshold it gives CI a verdict and a JUnit file with one test case per run:
#   quatgrasp sweep configs/sweeps/ci.yaml --out runs --fail-under 0 --fail-share 0.5
name: ci
base:
  - ../goblet_tall.yaml
  - ../goblet_coupe.yaml
matrix:
  optimizer.method: [bamsoo, soo, random]
set:
  optimizer.budget: 40
  optimizer.seed: 0
  rim_points.count: 3
