#!/usr/bin/env bash
# One of the paper's comparison tables (`fit-eval table --help`; the variants are
# configs/tables/TABLE.toml), after a release build of the binaries it runs:
#   scripts/table.sh TABLE [--config FILE] [--epochs N] [--seeds N] [--k LIST] [--out DIR]
#                    [--only a,b] [--set K=V]… [--devices LIST] [--jobs N] [--force]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet -p fit-data -p fit-train && exec target/release/fit-eval table "$@"
