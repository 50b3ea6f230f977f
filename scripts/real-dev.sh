#!/usr/bin/env bash
# Evaluates trained runs on real furniture in PartNet's layout (by default ../shared/real-dev,
# 51 IKEA models; any folder in that layout works) beside the random reference on the same
# samples: k = 1 and 2, both toolkits, in each run's own frame.
#
# Usage: scripts/real-dev.sh RUN [RUN …]      (each RUN a fit-train run folder)
#   REAL_DEV=DIR        the real furniture (default ../shared/real-dev)
#   REAL_DEV_OUT=DIR    prepared parts and tables (default runs/NAME, NAME the real folder's
#                       name: runs/real-dev for the default)
#   REAL_DEV_TOOLKITS=LIST  the toolkits (default original,blended; `box` is a user's box of
#                       parts, no copies of given parts: docs/metrics.md). The random reference
#                       of an output folder is evaluated once, on the first list it was run with.
#   REAL_DEV_PLACE=P    where the picked parts go: model (the predicted poses, default) or slots
#                       (`fit-eval --place slots`; use its own REAL_DEV_OUT, whose random
#                       reference is then placed the same way).
#   REAL_DEV_SELECT=S   how the candidates are ranked: model (default) or slots
#                       (`fit-eval --select slots`; its own REAL_DEV_OUT too).
# Each run is evaluated on the category it was trained on (its prepared data's manifest),
# the real furniture prepared with the run's own point count. Tables: OUT/NAME/ (NAME the run's
# path without runs/, slashes as dashes: runs/v2/chair/s0 → v2-chair-s0) and
# OUT/random-CATEGORY-POINTS/ (fit-eval's table1-test.{json,csv}, with 95 % intervals over
# samples, and samples.jsonl, one line a sample); scripts/real_dev_report.py pools them.
set -euo pipefail
cd "$(dirname "$0")/.."
real="${REAL_DEV:-../shared/real-dev}"
out="${REAL_DEV_OUT:-runs/$(basename "$real")}"
bin=target/release
toolkits="${REAL_DEV_TOOLKITS:-original,blended}"
place="${REAL_DEV_PLACE:-model}"
select="${REAL_DEV_SELECT:-model}"
[ $# -ge 1 ] || { echo "usage: scripts/real-dev.sh RUN [RUN …]" >&2; exit 2; }
[ -d "$real" ] || { echo "real-dev.sh: no folder $real (set REAL_DEV=DIR)" >&2; exit 1; }
for b in fit-data fit-eval; do
    [ -x "$bin/$b" ] || { echo "real-dev.sh: build first: cargo build --release -p fit-data -p fit-train" >&2; exit 1; }
done
for run in "$@"; do
    [ -f "$run/config.toml" ] || { echo "real-dev.sh: $run has no config.toml (not a fit-train run)" >&2; exit 1; }
    # The run's prepared data says its category and point count.
    prep=$(sed -n 's/^prep *= *"\(.*\)"/\1/p' "$run/config.toml" | head -1)
    manifest="$prep/train/manifest.json"
    [ -f "$manifest" ] || { echo "real-dev.sh: $manifest missing (the run's data.prep)" >&2; exit 1; }
    category=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["category"])' "$manifest")
    points=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["settings"]["points_per_part"])' "$manifest")
    dev="$out/prep-$category-$points"
    "$bin/fit-data" prepare --partnet "$real" --category "$category" --out "$dev" --points "$points" \
        --quiet >/dev/null
    # runs/v2/chair/given-s0 → v2-chair-given-s0
    name=$(echo "${run%/}" | sed 's#^runs/##; s#/#-#g')
    "$bin/fit-eval" --quiet --checkpoint "$run" --prep "$dev" --split test --k 1,2 \
        --toolkit "$toolkits" --place "$place" --select "$select" --out "$out/$name" --force \
        --dump-predictions "$out/$name/samples.jsonl"
    if [ ! -f "$out/random-$category-$points/samples.jsonl" ]; then
        "$bin/fit-eval" --quiet --config "$run/config.toml" --baseline random --prep "$dev" \
            --split test --k 1,2 --toolkit "$toolkits" --place "$place" --select "$select" \
            --out "$out/random-$category-$points" \
            --force --dump-predictions "$out/random-$category-$points/samples.jsonl"
    fi
done
