#!/usr/bin/env bash
# fit-complete's 3-D view and glTF output, checked in the tools people open them with:
# each bundled model (models/*) completes its example (examples/CATEGORY); headless Chromium
# (Debian's package, software GL: SwiftShader) opens completion.html from disk, offline, and
# its screenshot must show every added part's colour (scripts/screenshot_colours.py: a pixel
# count by hue); Khronos' glTF-Validator (npm gltf-validator, pinned below) must find no error
# in completed.glb. Installs Chromium and Node with apt-get when missing. CI runs it.
# Usage: scripts/browser-test.sh            (work files in target/browser-test/)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${BROWSER_TEST_OUT:-target/browser-test}"
validator_version="2.0.0-dev.3.10"
mkdir -p "$out"

need_apt=()
command -v chromium >/dev/null 2>&1 || need_apt+=(chromium)
command -v node >/dev/null 2>&1 || need_apt+=(nodejs)
command -v npm >/dev/null 2>&1 || need_apt+=(npm)
if [ ${#need_apt[@]} -gt 0 ]; then
    sudo_cmd=""
    [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
    export DEBIAN_FRONTEND=noninteractive
    echo "installing ${need_apt[*]}" >&2
    $sudo_cmd apt-get install -y -qq "${need_apt[@]}" >/dev/null \
        || { $sudo_cmd apt-get update -qq && $sudo_cmd apt-get install -y -qq "${need_apt[@]}" >/dev/null; }
fi
if [ ! -f "$out/npm/node_modules/gltf-validator/package.json" ]; then
    npm install --silent --no-audit --no-fund --prefix "$out/npm" "gltf-validator@$validator_version" >/dev/null
fi

# The release binary when there is one, else the one the tests built.
bin=target/release
[ -x "$bin/fit-complete" ] || bin=target/debug
[ -x "$bin/fit-complete" ] || cargo build -p fit-train --bin fit-complete
models=(models/*/card.json)
[ -f "${models[0]}" ] || { echo "browser-test.sh: no bundled model in models/" >&2; exit 1; }
chromium --version
for card in "${models[@]}"; do
    name=$(basename "$(dirname "$card")")
    [ -d "examples/$name" ] || continue
    done_dir="$out/$name"
    "$bin/fit-complete" --quiet --model "models/$name" --assembly "examples/$name/assembly.obj" \
        --toolkit "examples/$name/toolkit.obj" --out "$done_dir" >/dev/null
    page="$(cd "$done_dir" && pwd)/completion.html"
    # --virtual-time-budget lets the page's module scripts run before the screenshot.
    chromium --headless --no-sandbox --use-angle=swiftshader --enable-unsafe-swiftshader \
        --disable-dev-shm-usage --window-size=900,700 --virtual-time-budget=20000 \
        --screenshot="$done_dir/screenshot.png" "file://$page" >/dev/null 2>&1
    echo "== $name: completion.html in Chromium"
    python3 scripts/screenshot_colours.py "$done_dir/screenshot.png" "$page"
    echo "== $name: completed.glb"
    VALIDATOR_DIR="$(cd "$out/npm/node_modules" && pwd)" node scripts/validate_glb.mjs "$done_dir/completed.glb"
done
echo "browser test passed"
