#!/usr/bin/env bash
# The project's test command (README and CI): set up .venv, run ruff, run the whole test suite.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -k loopback`.
# Exits non-zero if the setup, ruff or any test fails, and also if pytest collects no test.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/setup.sh || { echo '[test] setup failed' >&2; exit 1; }

echo '[test] ruff check .'
.venv/bin/ruff check .
ruff_rc=$?

echo '[test] python -m pytest test -q'
.venv/bin/python -m pytest test -q "$@"
pytest_rc=$?
if [ "$pytest_rc" -eq 5 ]; then
  echo '[test] pytest collected no tests: that counts as a failure' >&2
fi

if [ "$ruff_rc" -ne 0 ] || [ "$pytest_rc" -ne 0 ]; then
  echo "[test] FAILED (ruff exit $ruff_rc, pytest exit $pytest_rc)" >&2
  exit 1
fi
echo '[test] all checks passed'
