#!/usr/bin/env bash
# `make demo`: the main job (soft_model.tools.demo): simulate and plot, run and record the simulated
# ROS graph, then the diagnosis story (identify the baseline, diagnose, add the top candidate, refit).
# Arguments are passed on (e.g. `bash scripts/demo.sh --skip graph`); outputs in demo_output/.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PY:-.venv/bin/python}"
exec "$PY" -m soft_model.tools.demo "$@"
