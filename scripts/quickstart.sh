#!/usr/bin/env bash
# Quickstart on built-in data: procedural chairs in PartNet's layout → prepared parts → stats.
# Usage: scripts/quickstart.sh [WORKDIR]   (default: runs/quickstart)
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-runs/quickstart}"
count="${QUICKSTART_SHAPES:-200}"
cargo build --release -p fit-data
bin=target/release
"$bin/fit-data" synth --category chair --count "$count" --seed 0 --out "$work/partnet"
"$bin/fit-data" prepare --partnet "$work/partnet" --category chair --out "$work/prep"
"$bin/fit-data" stats "$work/prep"
