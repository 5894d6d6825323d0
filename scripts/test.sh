#!/usr/bin/env bash
# The project's test command (README and CI): set up .venv, run ruff and mypy, run the whole
# test suite with the package's doctests on two pytest-xdist workers. Extra arguments go to
# pytest, e.g. `bash scripts/test.sh -k loopback`; `GSM_TEST_WORKERS=0` runs it in one
# process.
# Exits non-zero if the setup, ruff, mypy or any test fails, and also if pytest collects no
# test.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/setup.sh || { echo '[test] setup failed' >&2; exit 1; }

echo '[test] ruff check .'
.venv/bin/ruff check .
ruff_rc=$?

echo '[test] mypy (pyproject.toml [tool.mypy]: the package)'
.venv/bin/mypy
mypy_rc=$?

# Two pytest-xdist workers (GSM_TEST_WORKERS), a test file each at a time (module fixtures
# are built once); each worker on a ROS_DOMAIN_ID of its own (test/conftest.py).
workers=${GSM_TEST_WORKERS:-2}
echo "[test] python -m pytest test grasp_state_monitor -q -n $workers --dist loadfile (tests and doctests)"
.venv/bin/python -m pytest test grasp_state_monitor -q -n "$workers" --dist loadfile "$@"
pytest_rc=$?
if [ "$pytest_rc" -eq 5 ]; then
  echo '[test] pytest collected no tests: that counts as a failure' >&2
fi

if [ "$ruff_rc" -ne 0 ] || [ "$mypy_rc" -ne 0 ] || [ "$pytest_rc" -ne 0 ]; then
  echo "[test] FAILED (ruff exit $ruff_rc, mypy exit $mypy_rc, pytest exit $pytest_rc)" >&2
  exit 1
fi
echo '[test] all checks passed'
