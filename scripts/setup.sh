#!/usr/bin/env bash
# Set up the development environment in .venv (idempotent: run it as often as you like).
#
# 1. creates .venv with python3 (or $PYTHON) if it does not exist yet;
# 2. installs the pinned requirements.txt into it (ROS 2 Jazzy rclpy and messages as wheels,
#    rosbags, numpy, matplotlib, MuJoCo, pytest, ruff, ament linters, colcon);
# 3. installs this package into it in editable mode, so `import grasp_state_monitor` and the
#    console scripts (.venv/bin/grasp-state-demo, ...) run the code of this work tree;
# 4. compiles its bytecode, as pip and colcon do for an installed package (an editable
#    install leaves that to the first import, which cannot keep it under
#    PYTHONDONTWRITEBYTECODE: every command would compile the package again).
#
# Needs only python3 (3.11, with its venv module) and access to the package index.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

PYTHON=${PYTHON:-python3}
VENV=.venv
PIP_OPTS=(--disable-pip-version-check --quiet)

log() { printf '[setup] %s\n' "$*"; }

if [ -x "$VENV/bin/python" ] && "$VENV/bin/python" -c 'pass' 2>/dev/null; then
  log "using existing $VENV ($("$VENV/bin/python" --version 2>&1))"
else
  if ! command -v "$PYTHON" >/dev/null 2>&1; then
    log "error: $PYTHON not found; install Python 3.11 or set PYTHON=/path/to/python3.11" >&2
    exit 1
  fi
  log "creating $VENV with $("$PYTHON" --version 2>&1) ($(command -v "$PYTHON"))"
  if ! "$PYTHON" -m venv "$VENV"; then
    log "error: '$PYTHON -m venv' failed (on Debian/Ubuntu: apt-get install python3-venv)" >&2
    exit 1
  fi
fi

py="$VENV/bin/python"
version=$("$py" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
if [ "$version" != 3.11 ]; then
  log "warning: requirements.txt was verified with Python 3.11; $VENV has Python $version"
fi

log "pip install -r requirements.txt (pinned; already installed versions are kept)"
"$py" -m pip install "${PIP_OPTS[@]}" -r requirements.txt

# No build isolation: build with the pinned setuptools/wheel just installed (offline, fast).
log "pip install -e . (grasp_state_monitor, editable)"
"$py" -m pip install "${PIP_OPTS[@]}" --no-build-isolation --no-deps -e .

log "python -m compileall grasp_state_monitor (bytecode, as an installed package has it)"
"$py" -m compileall -q grasp_state_monitor >/dev/null

"$py" -c 'import grasp_state_monitor; print("[setup] import grasp_state_monitor:", grasp_state_monitor.__path__[0])'
log "done: $VENV is ready"
