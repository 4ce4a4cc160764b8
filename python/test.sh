#!/usr/bin/env bash
# Builds the glint Python package from source (maturin, via pip) into a virtual
# environment and runs its pytest suite. Run from anywhere; needs python3 (>= 3.8) and a
# Rust toolchain. Also builds the glint CLI (debug), which the parity tests compare with. The venv is $GLINT_VENV, else ./.venv-py (relative to the current
# directory); it is created if missing and reused afterwards (pip then rebuilds the wheel,
# incrementally, in the workspace's target/).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"
venv="${GLINT_VENV:-.venv-py}"
python="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
    echo "test.sh: creating the virtual environment $venv"
    "$python" -m venv "$venv"
fi
venv="$(cd "$venv" && pwd)"
# Keep the venv out of git status wherever it is (as Python 3.13's venv does).
[ -e "$venv/.gitignore" ] || echo '*' >"$venv/.gitignore"

# pytest and numpy first, then the package (pip fetches maturin as its build backend).
# distributed (Dask) and pytest-timeout for glint.farm and its tests (tests/test_farm.py).
"$venv/bin/python" -m pip install --quiet pytest numpy "distributed==2026.11.*" "pytest-timeout==2.*"
"$venv/bin/python" -m pip install --quiet --force-reinstall --no-deps "$repo/python"

# The CLI, for the Python-versus-CLI pixel comparisons (tests/test_cli_parity.py): the debug
# build that `cargo test --workspace` makes too.
cargo build --quiet -p glint-cli --manifest-path "$repo/Cargo.toml"
export GLINT_BIN="${GLINT_BIN:-${CARGO_TARGET_DIR:-$repo/target}/debug/glint}"
# The OIDN library ./test.sh installs, for the denoising tests (tests/test_denoise.py).
if [ -z "${GLINT_OIDN_LIB:-}" ] && [ -d "$repo/.oidn/oidn/lib.linux.x64" ]; then
    export GLINT_OIDN_LIB="$repo/.oidn/oidn/lib.linux.x64"
fi

# Run from the repo root, so that the source tree's python/glint (without the native
# module) does not shadow the installed package.
cd "$repo"
exec "$venv/bin/python" -m pytest -q -p no:cacheprovider python/tests "$@"
