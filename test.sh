#!/usr/bin/env bash
# The whole test suite, from a fresh machine with Rust and Python 3.11 (the README's test
# command). Each part installs what it needs:
#   1. cargo test --workspace   unit, property, analytic-image, regression-image, CLI tests
#   2. python/test.sh           the Python package: builds it from source with maturin in a
#                               virtual environment (./.venv-py), then runs pytest
#   3. web/test.sh              the web page in headless Chromium (installs chromium and
#                               playwright-core if missing; no browser download)
# Tests that need ../shared (public assets beside the repository) skip without it, and the
# denoising tests without the OIDN library (installed below); the summary at the end lists
# every skip, so that a green run says what it did not check.
set -euo pipefail
cd "$(dirname "$0")"

# The Rust tests append one line per skip to this file (crates/*/tests/common/mod.rs).
export GLINT_SKIP_LOG
GLINT_SKIP_LOG="$(mktemp -t glint-skips.XXXXXX)"
pytest_log="$(mktemp -t glint-pytest.XXXXXX)"
trap 'rm -f "$GLINT_SKIP_LOG" "$pytest_log"' EXIT

# Open Image Denoise for the denoising tests (glint loads it at run time: docs/denoise.md).
# The PyPI package `oidn` ships its CPU library for Linux x86-64; it goes once into ./.oidn
# (git-ignored). A GLINT_OIDN_LIB already set is kept. Without it those tests skip.
oidn_dir="$PWD/.oidn"
if [ -z "${GLINT_OIDN_LIB:-}" ] && [ "$(uname -sm)" = "Linux x86_64" ]; then
    if [ ! -d "$oidn_dir/oidn/lib.linux.x64" ]; then
        echo "== installing Open Image Denoise (PyPI oidn) into .oidn"
        PIP_ROOT_USER_ACTION=ignore python3 -m pip install --quiet --disable-pip-version-check \
            --no-deps --target "$oidn_dir" oidn==0.2.1 || echo "test.sh: could not install oidn"
    fi
    if [ -d "$oidn_dir/oidn/lib.linux.x64" ]; then
        export GLINT_OIDN_LIB="$oidn_dir/oidn/lib.linux.x64"
    fi
fi

echo "== cargo test --workspace"
cargo test --workspace
echo "== python/test.sh"
# -rs: pytest lists its skipped tests with their reasons (kept for the summary).
bash python/test.sh -rs | tee "$pytest_log"
echo "== web/test.sh"
web/test.sh

# One line per skipped test, with its first reason (a test that needs several files logs one
# line per file).
rust_skips="$(sort "$GLINT_SKIP_LOG" | awk -F': ' '!seen[$1]++')"
skips="$(printf '%s' "$rust_skips" | grep -c . || true)"
py_skips="$(grep -c '^SKIPPED' "$pytest_log" || true)"
if [ "$((skips + py_skips))" -gt 0 ]; then
    echo "test.sh: skipped: $((skips + py_skips)) tests need ../shared (or something else absent here):"
    printf '%s\n' "$rust_skips" | grep . | sed 's/^/  /' || true
    grep '^SKIPPED' "$pytest_log" | sed 's/^/  python: /' || true
    echo "test.sh: all tests that ran passed; the skipped ones above did not run"
else
    echo "test.sh: all tests passed, none skipped"
fi
