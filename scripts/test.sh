#!/usr/bin/env bash
# The project's test command (README "Tests"; CI runs exactly this).
# Installs the one non-Rust test dependency (numpy, for the DGL converter's round-trip test)
# when it is missing, then runs the whole workspace's tests.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! python3 -c 'import numpy' 2>/dev/null; then
  echo "installing numpy for the DGL converter test" >&2
  python3 -m pip install --quiet numpy
fi
if cargo nextest --version >/dev/null 2>&1; then
  exec cargo nextest run --workspace --no-fail-fast "$@"
else
  exec cargo test --workspace --no-fail-fast "$@"
fi
