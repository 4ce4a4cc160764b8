#!/usr/bin/env bash
# relMSE against the Mitsuba references of denoised and undenoised glint renders of the
# peers' scenes (docs/denoise.md): 4, 16 and 64 spp each rendered once with
# --denoise --keep-noisy (both images from one render), and 1024 spp undenoised; then a
# side-by-side PNG per scene (crops at full resolution).
#
#   PEERS=/path/to/peers GLINT_OIDN_LIB=... tools/peers/denoise_table.sh OUTDIR
#
# PEERS is a writable copy of ../shared/peers with its .venv set up (its README, "Setup");
# glint is target/release/glint (or $GLINT). Prints a Markdown table.
set -euo pipefail
[ $# -eq 1 ] || { echo "usage: PEERS=DIR $0 OUTDIR" >&2; exit 2; }
: "${PEERS:?set PEERS to a writable copy of ../shared/peers with its .venv}"
OUT=$1
HERE=$(cd "$(dirname "$0")" && pwd)
PY=$PEERS/.venv/bin/python
SCENES=${SCENES:-"cornell seed-spheres many-spheres"}
LOW=${LOW:-"4 16 64"}
HIGH=${HIGH-1024}
mkdir -p "$OUT"
rel() { "$PY" "$PEERS/compare.py" --json --no-flip "$1" "$PEERS/refs/$2_mitsuba_ref.exr" |
    python3 -c "import json,sys; print('%.3g' % json.load(sys.stdin)['relmse'])"; }
render() {  # scene spp [--denoise]
  python3 "$HERE/glint_adapter.py" "$PEERS/scenes/$1.json" --spp "$2" --threads 2 --seed 0 \
      --out "$OUT/$1_$2" --timing "$OUT/$1_$2.json" "${@:3}" >/dev/null
}
echo "| scene | spp | relMSE as rendered | relMSE denoised |"
echo "|---|---:|---:|---:|"
for s in $SCENES; do
  for n in $LOW; do
    render "$s" "$n" --denoise
    echo "| $s | $n | $(rel "$OUT/${s}_$n.noisy.exr" "$s") | $(rel "$OUT/${s}_$n.exr" "$s") |"
  done
  if [ -n "$HIGH" ]; then  # HIGH= (empty) skips the long render
    render "$s" "$HIGH"
    echo "| $s | $HIGH | $(rel "$OUT/${s}_$HIGH.exr" "$s") | |"
  fi
done
"$PY" "$HERE/denoise_pictures.py" "$PEERS" "$OUT" $SCENES
