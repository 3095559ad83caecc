# One-command set-up: every target creates .venv and installs the project if needed.
VENV ?= .venv
PY := $(VENV)/bin/python
QG := $(VENV)/bin/quatgrasp
STAMP := $(VENV)/.installed
# MuJoCo renders offscreen through EGL on Linux only; elsewhere it picks its own backend (or the report
# falls back to matplotlib)
ifeq ($(shell uname -s),Linux)
export MUJOCO_GL ?= egl
endif

.PHONY: venv run test test-slow bench study study-confirm study-third study-fourth study-pooled clean

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,cluster,peers]'
	touch $(STAMP)

venv: $(STAMP)

## The main job: the bundled example experiment, then its report.
run: $(STAMP)
	mkdir -p runs
	$(QG) run configs/example.yaml --out runs > runs/.last-run.log
	$(QG) report "$$(tail -n 1 runs/.last-run.log)"

## The default test suite (a few minutes).
test: $(STAMP)
	$(PY) -m pytest

## Slower checks, kept out of the default suite.
test-slow: $(STAMP)
	$(PY) -m pytest -m slow

## Benchmarks: optimisers on known functions, grasp evaluation speed, and a run's time per evaluation.
bench: $(STAMP)
	$(QG) bench --out runs/bench
	$(QG) bench --grasp --out runs/bench
	$(QG) bench --overhead configs/example.yaml --out runs/bench
	$(PY) -m pytest -m slow

## The study: the yardsticks of the test split (best-known grasps and R* per rim point, made once if missing),
## every method on the test split (resumable), then the criteria, tables and figures into docs/study/.
# How every test split's yardsticks are made (the same for all, so their R* and best-known epsilon compare).
BEST_KNOWN := --grid 5000 --refine 300 --robust 20

docs/study/best_known.json: | $(STAMP)
	$(QG) best-known configs/sweeps/heldout.yaml $(BEST_KNOWN) --out $@

study: $(STAMP) docs/study/best_known.json
	$(QG) sweep configs/sweeps/heldout.yaml --out runs
	$(QG) study runs/heldout --best-known docs/study/best_known.json --out docs/study

## The second test split (configs/sweeps/confirm.yaml): the same, into docs/study/confirm/.
docs/study/confirm/best_known.json: | $(STAMP)
	$(QG) best-known configs/sweeps/confirm.yaml $(BEST_KNOWN) --out $@

study-confirm: $(STAMP) docs/study/confirm/best_known.json
	$(QG) sweep configs/sweeps/confirm.yaml --out runs
	$(QG) study runs/confirm --best-known docs/study/confirm/best_known.json --out docs/study/confirm

## The third test split (configs/sweeps/third.yaml): the same, into docs/study/third/.
docs/study/third/best_known.json: | $(STAMP)
	$(QG) best-known configs/sweeps/third.yaml $(BEST_KNOWN) --out $@

study-third: $(STAMP) docs/study/third/best_known.json
	$(QG) sweep configs/sweeps/third.yaml --out runs
	$(QG) study runs/third --best-known docs/study/third/best_known.json --out docs/study/third

## A fourth test split, for the kinematic guide (its yardsticks are frozen). docs/study/fourth judges what these
## three sweeps run (fourth.yaml's core, its unguided peers at 300, the lift check on the pans); the rest of
## fourth.yaml resumes into the same folder: quatgrasp sweep configs/sweeps/fourth.yaml --out runs
docs/study/fourth/best_known.json: | $(STAMP)
	$(QG) best-known configs/sweeps/fourth.yaml $(BEST_KNOWN) --out $@

study-fourth: $(STAMP) docs/study/fourth/best_known.json
	$(QG) sweep configs/sweeps/fourth_core.yaml --out runs
	$(QG) sweep configs/sweeps/fourth_peers.yaml --out runs
	$(QG) sweep configs/sweeps/fourth_lift.yaml --out runs
	$(QG) study runs/fourth --best-known docs/study/fourth/best_known.json --out docs/study/fourth

## The three test splits judged together (each with its own yardsticks), into docs/study/pooled/.
study-pooled: $(STAMP) docs/study/best_known.json docs/study/confirm/best_known.json docs/study/third/best_known.json
	$(QG) study runs/heldout runs/confirm runs/third --best-known docs/study/best_known.json \
		--best-known docs/study/confirm/best_known.json --best-known docs/study/third/best_known.json \
		--out docs/study/pooled --no-figure

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
