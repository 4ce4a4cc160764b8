#!/usr/bin/env bash
# The web page's tests, from a fresh Debian machine: builds the WebAssembly module and the
# native glint, makes sure Chromium and playwright-core are there (no browser download),
# then drives the page in headless Chromium (web/tests/run.mjs). Run from anywhere:
#
#   web/test.sh
#
# Screenshots, the native PFM and native-vs-wasm.json end up in web/test-artifacts/.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)

if ! command -v cargo >/dev/null 2>&1; then
    curl --proto '=https' --tlsv1.2 -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal
    # shellcheck disable=SC1091
    . "$HOME/.cargo/env"
fi

echo "== wasm32 target and the WebAssembly module (release)"
rustup target add wasm32-unknown-unknown
web/build.sh

echo "== native glint (release), for the pixel comparison"
cargo build --release --bin glint

# Root can install what is missing; others need it installed already.
as_root() {
    if [ "$(id -u)" = 0 ]; then "$@"; elif command -v sudo >/dev/null 2>&1; then sudo "$@"; else
        echo "need root to run: $*" >&2
        return 1
    fi
}

echo "== Chromium"
if [ ! -x /usr/bin/chromium ]; then
    as_root apt-get update
    DEBIAN_FRONTEND=noninteractive as_root apt-get install -y --no-install-recommends chromium
fi
/usr/bin/chromium --version 2>/dev/null || true

echo "== node and playwright-core (no browser download)"
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    as_root apt-get update
    DEBIAN_FRONTEND=noninteractive as_root apt-get install -y --no-install-recommends nodejs npm
fi
node --version
export PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1
(cd web && npm ci --no-audit --no-fund)

echo "== the pixel comparison's negative controls (NaN, short buffers)"
node web/tests/compare.test.mjs
echo "== the WebGPU size checks (a scene beyond the adapter falls back by name)"
node web/tests/gpu_limits.test.mjs

echo "== browser tests"
node web/tests/run.mjs
echo "web/test.sh: passed in $(($(date +%s) - start)) s"
