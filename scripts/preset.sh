#!/usr/bin/env bash
# A longer preset on built-in data, as Table 1 of its config: procedural shapes of CATEGORY
# (5 000 chairs, 2 000 tables or lamps; PRESET_SHAPES overrides) prepared at 256 points a
# part, fit-train configs/synth-CATEGORY.toml (about an hour on 2 CPU cores), fit-eval at
# k = 1, 2, 3 on both toolkits. Runs in runs/synth-CATEGORY/table1/fit/; an interrupted
# training is resumed, a finished one reused (--force trains again); other options are
# `fit-eval table`'s (`--set KEY=VALUE`, `--seeds N`, …).
#   scripts/preset.sh chair|table|lamp [--force] [--set KEY=VALUE]… [--seeds N]
set -euo pipefail
cd "$(dirname "$0")/.."
case "${1:-}" in chair | table | lamp) ;; *) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0" >&2; exit 2 ;; esac
exec scripts/table.sh 1 --config "configs/synth-$1.toml" --k 1,2,3 --out "runs/synth-$1" "${@:2}"
