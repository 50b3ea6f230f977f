#!/usr/bin/env bash
# A longer preset on built-in data: procedural shapes of CATEGORY in PartNet's layout (5 000
# chairs, 2 000 tables or lamps; scripts/builtin-data.sh) →
# prepared parts (256 points) → fit-train configs/synth-CATEGORY.toml (about an hour on 2 CPU
# cores) → fit-eval (Table 1: k = 1, 2, 3, original and blended toolkits, test split).
#
#   scripts/preset.sh chair|table|lamp [--resume | --force] [--set KEY=VALUE]…
#
# Work files go to runs/synth-CATEGORY/. Data already made is reused; --resume continues an
# interrupted training from its newest checkpoint, --force replaces a finished one (without
# either, fit-train refuses a run folder that holds checkpoints); --set overrides the config (e.g.
# --set train.seed=1 --set train.out='"runs/synth-chair/train-seed1"').
set -euo pipefail
cd "$(dirname "$0")/.."
category="${1:-}"
case "$category" in
  chair|table|lamp) shift ;;
  *) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0" >&2; exit 2 ;;
esac
work="runs/synth-$category"
source scripts/builtin-data.sh
count=$(preset_shapes "$category")
start=$(date +%s)
cargo build --release -p fit-data -p fit-train
built=$(date +%s)
bin=target/release
make_data "$bin" "$category" "$count" "$work"
"$bin/fit-train" --config "configs/synth-$category.toml" "$@"
# The run folder the overrides name (train.out), else the config's.
run="$work/train"
for arg in "$@"; do
  case "$arg" in train.out=*) run="${arg#train.out=}"; run="${run//\"/}" ;; esac
done
"$bin/fit-eval" --checkpoint "$run"
end=$(date +%s)
echo "preset $category finished in $(( end - start )) s: build $(( built - start )) s, data + training + evaluation $(( end - built )) s"
