#!/usr/bin/env bash
# The GPU path: builds fit-train with the wgpu feature and runs the CPU ↔ wgpu parity test
# (forward, loss, one AdamW step; a checkpoint written on the CPU loaded on wgpu).
# Needs a Vulkan driver; without a GPU, Debian's `mesa-vulkan-drivers` (llvmpipe) works.
# The first run compiles the wgpu stack (~25 min on 2 cores) and shaders (~1 min).
set -euo pipefail
cd "$(dirname "$0")/.."
if command -v vulkaninfo >/dev/null 2>&1; then vulkaninfo --summary 2>/dev/null | grep -E "deviceName|apiVersion" | head -2 || true; fi
if cargo nextest --version >/dev/null 2>&1; then
  exec cargo nextest run -p fit-train --features wgpu --test end_to_end --no-fail-fast -E 'test(gpu_parity)' "$@"
else
  exec cargo test -p fit-train --features wgpu --test end_to_end --no-fail-fast gpu_parity "$@"
fi
