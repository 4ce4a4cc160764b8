#!/usr/bin/env bash
# The whole test suite, from a fresh machine with Rust and Python 3.11 (the README's test
# command). Each part installs what it needs:
#   1. cargo test --workspace   unit, property, analytic-image, regression-image, CLI tests
#   2. python/test.sh           the Python package: builds it from source with maturin in a
#                               virtual environment (./.venv-py), then runs pytest
#   3. web/test.sh              the web page in headless Chromium (installs chromium and
#                               playwright-core if missing; no browser download)
set -euo pipefail
cd "$(dirname "$0")"
echo "== cargo test --workspace"
cargo test --workspace
echo "== python/test.sh"
bash python/test.sh
echo "== web/test.sh"
web/test.sh
echo "test.sh: all tests passed"
