#!/usr/bin/env bash
# Builds crates/glint-wasm for the browser and puts the module at web/pkg/glint_wasm.wasm.
# Needs only rustup's wasm32-unknown-unknown target (no wasm-bindgen, no wasm-pack).
set -euo pipefail
cd "$(dirname "$0")/.."
rustup target add wasm32-unknown-unknown >/dev/null 2>&1 || true
# The workspace's release profile keeps debug info (for native profiling); the browser does
# not need it, so it is left out here (17 MB -> about 1 MB). This only affects the
# wasm32 build, which lives in its own folder under target/.
CARGO_PROFILE_RELEASE_DEBUG=0 CARGO_PROFILE_RELEASE_STRIP=debuginfo \
    cargo build --release --target wasm32-unknown-unknown -p glint-wasm
mkdir -p web/pkg
cp target/wasm32-unknown-unknown/release/glint_wasm.wasm web/pkg/glint_wasm.wasm
echo "built web/pkg/glint_wasm.wasm ($(du -h web/pkg/glint_wasm.wasm | cut -f1))"
