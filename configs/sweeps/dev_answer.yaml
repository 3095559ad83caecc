# The answer stage's candidate order on the development split: the best band by objective, or clearest of
# the band's edge first (robustness.candidate_order). The four development objects at the rim points of
# seeds 0 and 1, optimiser seeds 0-2: 120 searches per order, default BaMSOO, the default answer stage.
# The searches are those of dev.yaml, dev_hard.yaml and dev_narrow.yaml (the same configs but for the
# robustness section), so their logs can be replayed into these folders and only the answer stage
# simulated; run on its own, this sweep searches from scratch with the same result.
#   nice -n 5 quatgrasp sweep configs/sweeps/dev_answer.yaml --out runs --jobs 2   # -> runs/dev_answer/
# The results are in docs/search.md ("Clearance order").
name: dev_answer
base:
  - ../goblet_tall.yaml
  - ../pan_medium.yaml
  - ../dev/mug_slim.yaml
  - ../dev/pan_deep.yaml
matrix:
  robustness.candidate_order: [objective, clearance]
  optimizer.seed: [0, 1, 2]
  rim_points.seed: [0, 1]
set:
  optimizer.budget: 300
  rim_points.count: 5
