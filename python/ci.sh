#!/usr/bin/env bash
# Builds the Python package as a user would (a fresh virtual environment, `pip install
# ./python`) and runs its test suite. Called from .ci/run after the Rust tests, so that
# the CLI round-trip tests find target/debug/craneplan (or set CRANEPLAN_BIN).
#
# Environment: CRANEPLAN_PY_VENV (where to create the venv; default python/.venv, made
# anew every run), CARGO_TARGET_DIR (default python/target, kept between runs).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
venv="${CRANEPLAN_PY_VENV:-$PWD/python/.venv}"
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/pip" install -q --disable-pip-version-check "./python[test]"
echo "python: built and installed in $(( $(date +%s) - start )) s"
# In CI the CLI round trips must run, not skip.
if [ "${CI:-}" = "true" ]; then
  export CRANEPLAN_REQUIRE_CLI=1
fi
# The installed package is tested: run from python/ with the venv's pytest (not
# `python -m pytest`, which would put python/craneplan, the sources, on sys.path).
(cd python && "$venv/bin/pytest" -q -rs tests)
echo "python: finished in $(( $(date +%s) - start )) s"
