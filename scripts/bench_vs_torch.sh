#!/usr/bin/env bash
# The FiT train step in fit-rs against its PyTorch twin (scripts/torch_twin.py), on this machine,
# at the paper's sizes (batch 8, 10 given + 1 missing, toolkit of 30, 1000 points a part).
#
#   scripts/bench_vs_torch.sh [--install] [--dense] [--steps N] [--batch B]
#
#   --install   create the venv (default .venv-torch, or $FIT_TORCH_VENV) and pip-install torch,
#               numpy and scipy into it (the CPU wheels from PyPI; several GB with torch's deps)
#   --dense     also time the twin with the dense Chamfer (≈ 1 min a step and ≈ 18 GB here)
#   --steps N   timed steps after one warm-up step (default 5; medians are reported)
#
# Prints each implementation's JSON line, then a Markdown table of times, peak memory and the
# ratio fit-rs / twin. Both sides use every core (torch.set_num_threads = nproc).
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${FIT_TORCH_VENV:-.venv-torch}"
install=0 dense=0 steps=5 batch=8
while [ $# -gt 0 ]; do
  case "$1" in
    --install) install=1 ;;
    --dense) dense=1 ;;
    --steps) steps="$2"; shift ;;
    --batch) batch="$2"; shift ;;
    *) echo "bench_vs_torch.sh: unknown argument '$1' (see the header of $0)" >&2; exit 2 ;;
  esac
  shift
done

if [ "$install" = 1 ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet torch numpy scipy
fi
if [ -x "$venv/bin/python" ]; then
  py="$venv/bin/python"
elif python3 -c 'import torch, scipy' 2>/dev/null; then
  py=python3
else
  echo "bench_vs_torch.sh: no PyTorch found (looked in $venv and python3); run with --install" >&2
  exit 1
fi

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
cargo build --release --quiet -p fit-train --bin fit-train
echo "== fit-rs (flex)" >&2
target/release/fit-train --bench-step --device cpu --batch "$batch" --steps "$steps" | tee "$out/rust.json"
"$py" scripts/torch_twin.py --check >&2
echo "== PyTorch twin, tiled Chamfer" >&2
"$py" scripts/torch_twin.py --chamfer tiled --batch "$batch" --steps "$steps" | tee "$out/tiled.json"
# fit-rs raises glibc's mmap and trim thresholds at start-up (crates/fit-train/src/allocator.rs);
# the same settings for the twin, so the comparison is not about malloc.
echo "== PyTorch twin, tiled Chamfer, fit-rs's malloc thresholds" >&2
GLIBC_TUNABLES=glibc.malloc.mmap_threshold=1073741824:glibc.malloc.trim_threshold=1073741824 \
  "$py" scripts/torch_twin.py --chamfer tiled --batch "$batch" --steps "$steps" | tee "$out/tiled-malloc.json"
if [ "$dense" = 1 ]; then
  echo "== PyTorch twin, dense Chamfer" >&2
  "$py" scripts/torch_twin.py --chamfer dense --batch "$batch" --steps "$steps" | tee "$out/dense.json"
fi

python3 - "$out" <<'PY'
import json, os, sys
out = sys.argv[1]
rows = [(name, json.load(open(os.path.join(out, f)))) for name, f in
        [("fit-rs", "rust.json"), ("PyTorch, tiled Chamfer", "tiled.json"),
         ("PyTorch, tiled Chamfer, fit-rs's malloc thresholds", "tiled-malloc.json"), ("PyTorch, dense Chamfer", "dense.json")]
        if os.path.exists(os.path.join(out, f))]
rust = rows[0][1]
print()
print("| implementation | backend | step (ms) | forward + losses (ms) | peak RSS (MB) | fit-rs step / this | fit-rs RSS / this |")
print("|---|---|---|---|---|---|---|")
for name, r in rows:
    ratio = rust["step_ms_median"] / r["step_ms_median"]
    mem = (rust["peak_rss_mb"] / r["peak_rss_mb"]) if r.get("peak_rss_mb") and rust.get("peak_rss_mb") else float("nan")
    print(f"| {name} | {r['backend']} | {r['step_ms_median']:.0f} | {r['forward_ms_median']:.0f} | {r['peak_rss_mb']:.0f} | {ratio:.3f} | {mem:.2f} |")
print(f"\nbatch {rust['batch']}, median of {rust['steps']} steps after one warm-up, {os.cpu_count()} cores")
PY
