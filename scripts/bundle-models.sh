#!/usr/bin/env bash
# The bundled models: for each category, the built-in data (scripts/real-data.sh), a training
# with configs/model-CATEGORY.toml, its figures (the procedural test split; ../shared/real-dev
# when that folder exists; each with the model's scores and poses, and with fit-complete's slot
# selection and placement),
# and `fit-train export` into models/CATEGORY (weights, card, config).
#
# Usage: scripts/bundle-models.sh [--replace] [CATEGORY …]     (default: chair table storage)
#   --replace   write over models/CATEGORY (else an existing model folder is refused)
#   REAL_DEV=DIR  real furniture in PartNet's layout for the card's second figure set
#                 (default ../shared/real-dev; skipped, and said so, when absent)
# A finished training (runs/models/CATEGORY/train with its calibration) is reused, so an
# interrupted bundle resumes where it stopped; delete that folder to retrain.
set -euo pipefail
cd "$(dirname "$0")/.."
replace=()
categories=()
for a in "$@"; do
    case "$a" in
        --replace) replace=(--replace) ;;
        -*) echo "bundle-models.sh: unknown option $a" >&2; exit 2 ;;
        *) categories+=("$a") ;;
    esac
done
[ ${#categories[@]} -gt 0 ] || categories=(chair table storage)
real="${REAL_DEV:-../shared/real-dev}"
bin=target/release
cargo build --release -p fit-data -p fit-train
commit=$(git rev-parse --short HEAD)
git diff --quiet HEAD -- crates configs scripts Cargo.toml Cargo.lock || commit="$commit-dirty"
cpu=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1)
machine="${cpu:-unknown CPU}, $(nproc) cores"
for c in "${categories[@]}"; do
    config="configs/model-$c.toml"
    [ -f "$config" ] || { echo "bundle-models.sh: no $config" >&2; exit 1; }
    run="runs/models/$c/train"
    [ -f "runs/v2/$c/prep/train/manifest.json" ] || scripts/real-data.sh "$c"
    if [ ! -f "$run/calibration.json" ]; then
        "$bin/fit-train" --config "$config" --quiet --force
    fi
    test_out="runs/models/$c/eval-test"
    "$bin/fit-eval" --quiet --checkpoint "$run" --split test --k 1,2 \
        --toolkit original,blended,box --out "$test_out" --force
    "$bin/fit-eval" --quiet --checkpoint "$run" --split test --k 1,2 \
        --toolkit original,blended,box --place slots --select slots --out "$test_out" --force
    figures=(--figures "procedural test split (generator v2, seed 0, $c)|fit-eval --checkpoint $run --split test --k 1,2 --toolkit original,blended,box|$test_out/table1-test.json")
    figures+=(--figures "procedural test split, slot selection and placement|fit-eval --checkpoint $run --split test --k 1,2 --toolkit original,blended,box --place slots --select slots|$test_out/table1-test-slots-select.json")
    if [ -d "$real" ]; then
        REAL_DEV="$real" REAL_DEV_OUT=runs/models/real-dev REAL_DEV_TOOLKITS=original,blended,box \
            scripts/real-dev.sh "$run"
        manifest="runs/v2/$c/prep/train/manifest.json"
        category=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["category"])' "$manifest")
        points=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["settings"]["points_per_part"])' "$manifest")
        items=$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["shapes"]))' \
            "runs/models/real-dev/prep-$category-$points/test/manifest.json")
        figures+=(--figures "real IKEA furniture ($(basename "$real"), $items items of $category)|scripts/real-dev.sh $run|runs/models/real-dev/models-$c-train/table1-test.json")
        REAL_DEV="$real" REAL_DEV_OUT=runs/models/real-dev-select REAL_DEV_TOOLKITS=original,blended,box \
            REAL_DEV_PLACE=slots REAL_DEV_SELECT=slots scripts/real-dev.sh "$run"
        figures+=(--figures "real IKEA furniture, slot selection and placement|REAL_DEV_PLACE=slots REAL_DEV_SELECT=slots scripts/real-dev.sh $run|runs/models/real-dev-select/models-$c-train/table1-test-slots-select.json")
    else
        echo "bundle-models.sh: no $real: the card of $c carries the procedural figures only" >&2
    fi
    "$bin/fit-train" export --run "$run" --out "models/$c" --name "$c" --recipe "$config" \
        --generator v2 --commit "$commit" --machine "$machine" "${figures[@]}" "${replace[@]}"
done
du -sh models/* | sed 's/^/size: /'
