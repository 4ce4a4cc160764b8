#!/usr/bin/env bash
# One command: builds the WebAssembly module, then serves web/ on http://127.0.0.1:8000/
# (or the port given as the first argument). Needs cargo (rustup) and node.
set -euo pipefail
cd "$(dirname "$0")"
./build.sh
exec node server.mjs "${1:-8000}"
