# Example GitHub Actions workflow: run quatgrasp's CI sweep on every push and pull request, fail the job
# when too many rim points end without a force-closure grasp, and publish the JUnit file (one test case
# per run) and the sweep's report folder. Copy to .github/workflows/grasp-sweep.yml.
name: grasp-sweep

on:
  push:
  pull_request:

permissions:
  contents: read
  checks: write               # the JUnit reporter publishes one check with a line per run

jobs:
  sweep:
    runs-on: ubuntu-latest
    timeout-minutes: 20
    env:
      MUJOCO_GL: egl          # offscreen rendering for the report's grasp pictures
    steps:
      - uses: actions/checkout@v4

      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
          cache: pip

      - name: System libraries for offscreen MuJoCo rendering
        run: sudo apt-get update && sudo apt-get install -y libegl1 libgl1

      - name: Install quatgrasp
        run: python -m pip install .

      # Exit 1 (a failed job) when more than 25 % of the rim points end with best epsilon below 0,
      # i.e. without force closure. Exit 2 means the sweep file or a config is wrong.
      - name: Sweep
        run: quatgrasp sweep configs/sweeps/ci.yaml --out runs --fail-under 0 --fail-share 0.25

      - name: Report
        if: always()
        run: quatgrasp report runs/ci

      - name: Publish the JUnit results
        if: always()
        uses: mikepenz/action-junit-report@v4
        with:
          report_paths: runs/ci/junit.xml
          check_name: grasp sweep

      - name: Upload the report and the run folders
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: grasp-sweep-report
          path: |
            runs/ci/junit.xml
            runs/ci/summary.csv
            runs/ci/summary.json
            runs/ci/comparison.png
            runs/ci/report/
            runs/ci/*/report/
            runs/ci/*/summary.json
