#!/usr/bin/env bash
# The training data of the real-furniture recipe: COUNT items of CATEGORY (chair, table or
# storage) from the second generator, prepared with 256 points a part, in runs/v2/CATEGORY/.
# Usage: scripts/real-data.sh CATEGORY [COUNT]   (COUNT defaults to 1200)
#        configs/v2-CATEGORY.toml then trains on it.
set -euo pipefail
cd "$(dirname "$0")/.."
category="${1:?usage: scripts/real-data.sh chair|table|storage [COUNT]}"
count="${2:-1200}"
bin=target/release
[ -x "$bin/fit-data" ] || cargo build --release -p fit-data
work="runs/v2/$category"
"$bin/fit-data" synth --generator v2 --category "$category" --count "$count" --seed 0 --out "$work/partnet"
"$bin/fit-data" prepare --partnet "$work/partnet" --category "$category" --out "$work/prep" --points 256
