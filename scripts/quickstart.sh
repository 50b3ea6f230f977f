#!/usr/bin/env bash
# Quickstart on built-in data: procedural chairs in PartNet's layout → prepared parts →
# fit-train (configs/quickstart.toml) → fit-eval (Table 1, and the random reference).
# Usage: scripts/quickstart.sh            (work files in runs/quickstart/)
set -euo pipefail
cd "$(dirname "$0")/.."
work=runs/quickstart
count="${QUICKSTART_SHAPES:-1200}"
start=$(date +%s)
cargo build --release -p fit-data -p fit-train
built=$(date +%s)
bin=target/release
"$bin/fit-data" synth --category chair --count "$count" --seed 0 --out "$work/partnet"
"$bin/fit-data" prepare --partnet "$work/partnet" --category chair --out "$work/prep" --points 256
"$bin/fit-data" stats "$work/prep" | sed -n '/== test/,$p'
# A quickstart run again replaces the earlier one (fit-train refuses a run folder that holds
# checkpoints unless told).
[ -d "$work/train/checkpoint" ] && echo "replacing the earlier quickstart run in $work/train" >&2
# Two CPU workers in one process, each half of every batch (the same updates; one process
# keeps only ~1.2 of the 2 cores busy), each drawing its dropout masks from its own seeded
# generator (fit-model's dropout.rs), so the run repeats exactly: docs/training.md section 16.
"$bin/fit-train" --config configs/quickstart.toml --devices cpu:0,cpu:1 --force
"$bin/fit-eval" --config configs/quickstart.toml --checkpoint "$work/train"
"$bin/fit-eval" --config configs/quickstart.toml --baseline random --k 1 --toolkit original --out "$work/eval-random"
end=$(date +%s)
echo "quickstart finished in $(( end - start )) s: build $(( built - start )) s, data + training + evaluation $(( end - built )) s"
