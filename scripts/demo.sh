#!/usr/bin/env bash
# The project's demo command (README): set up .venv, then run grasp-state-demo.
# Arguments go to grasp-state-demo, e.g. `bash scripts/demo.sh --help`.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/setup.sh
echo "[demo] .venv/bin/grasp-state-demo $*"
exec .venv/bin/grasp-state-demo "$@"
