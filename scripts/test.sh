#!/usr/bin/env bash
# The project's test command (README and CI): set up .venv, run ruff and mypy, build the
# documentation site with warnings as errors, run the whole test suite with the package's
# doctests on two pytest-xdist workers. Extra arguments go to pytest, e.g.
# `bash scripts/test.sh -k loopback`; `GSM_TEST_WORKERS=0` runs it in one process.
# Exits non-zero if the setup, ruff, mypy, the docs build, the compiled code's warm-up or any
# test fails, and also if pytest collects no test.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/setup.sh || { echo '[test] setup failed' >&2; exit 1; }

# The package's processes call the ahead-of-time kernel that the setup built (pip install -e
# .: grasp_state_monitor/core/march/aot.py). The tests that hold it to numba's compiled code,
# and the reference oracle's, call numba's: its cache (grasp_state_monitor/core/march/
# __pycache__) is filled (a fresh clone: compiled, 10-20 s of one core) or loaded while ruff,
# mypy and the docs run, so that the two test workers load it instead of each compiling the
# same code at once.
GSM_KERNEL=jit .venv/bin/python -c \
  'from grasp_state_monitor.core.plane.classify import warm_up; warm_up()' &
warm_pid=$!

echo '[test] ruff check .'
.venv/bin/ruff check .
ruff_rc=$?

echo '[test] mypy (pyproject.toml [tool.mypy]: the package)'
.venv/bin/mypy
mypy_rc=$?

# The site from scratch into a temporary directory (no cache that could hide a stale page):
# a broken reference, a page missing from a toctree, a link to a page or section that does
# not exist or a parameter that no table shows is an error. Nothing is fetched (no
# intersphinx, no linkcheck).
docs_out=$(mktemp -d)
echo "[test] sphinx-build -W --keep-going -b html docs $docs_out"
docs_start=$SECONDS
.venv/bin/sphinx-build -W --keep-going -q -b html docs "$docs_out"
docs_rc=$?
echo "[test] docs built in $((SECONDS - docs_start)) s"
rm -rf "$docs_out"

warm_start=$SECONDS
wait "$warm_pid"
warm_rc=$?
echo "[test] compiled code cached (waited $((SECONDS - warm_start)) s for it, exit $warm_rc)"

# Two pytest-xdist workers (GSM_TEST_WORKERS), a test file each at a time (module fixtures
# are built once); each worker on a ROS_DOMAIN_ID of its own (test/conftest.py).
workers=${GSM_TEST_WORKERS:-2}
echo "[test] python -m pytest test grasp_state_monitor -q -n $workers --dist loadfile (tests and doctests)"
.venv/bin/python -m pytest test grasp_state_monitor -q -n "$workers" --dist loadfile "$@"
pytest_rc=$?
if [ "$pytest_rc" -eq 5 ]; then
  echo '[test] pytest collected no tests: that counts as a failure' >&2
fi

if [ "$ruff_rc" -ne 0 ] || [ "$mypy_rc" -ne 0 ] || [ "$docs_rc" -ne 0 ] \
    || [ "$warm_rc" -ne 0 ] || [ "$pytest_rc" -ne 0 ]; then
  echo "[test] FAILED (ruff exit $ruff_rc, mypy exit $mypy_rc, docs exit $docs_rc," \
    "compiled code exit $warm_rc, pytest exit $pytest_rc)" >&2
  exit 1
fi
echo '[test] all checks passed'
