"""Experiments: YAML configs, the MCAP evaluation log, the runner (`quatgrasp run`, `--resume`), summary.json."""
