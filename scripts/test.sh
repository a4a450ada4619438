#!/usr/bin/env bash
# The whole test suite: the C++ tests (ctest) and the Python tests (pytest).
# Expects scripts/setup.sh to have run (README's test command runs both).
set -uo pipefail
cd "$(dirname "$0")/.."
status=0
echo "== C++ tests (ctest) =="
ctest --test-dir build --output-on-failure -j "$(nproc)" || status=1
echo "== Python tests (pytest) =="
.venv/bin/python -m pytest -q -ra --durations=25 tests/python || status=1
exit $status
