#!/usr/bin/env bash
# Paired, alternating path-tracing runs at equal spp: Mitsuba 3 llvm_ad_rgb (the peers
# harness's adapter) and one or more glint binaries (tools/peers/glint_adapter.py), on the
# peers' canonical scenes, 2 threads; prints render seconds and relMSE against the stored
# references for every round, then the medians.
#
#   PEERS=/path/to/peers tools/peers/pair_mitsuba.sh [-r ROUNDS] [-s SPP] GLINT [GLINT ...]
#
# PEERS is a writable copy of ../shared/peers with its .venv set up (its README, "Setup").
set -euo pipefail
R=3; SPP=64
while getopts "r:s:" o; do case $o in r) R=$OPTARG ;; s) SPP=$OPTARG ;; *) exit 2 ;; esac; done
shift $((OPTIND - 1))
[ $# -ge 1 ] || { echo "usage: PEERS=DIR $0 [-r ROUNDS] [-s SPP] GLINT [GLINT ...]" >&2; exit 2; }
: "${PEERS:?set PEERS to a writable copy of ../shared/peers with its .venv}"
HERE=$(cd "$(dirname "$0")" && pwd)
SCENES=${SCENES:-"cornell seed-spheres many-spheres"}
PY=$PEERS/.venv/bin/python
mkdir -p "$PEERS/out"
rel() { "$PY" "$PEERS/compare.py" --json --no-flip "$1" "$PEERS/refs/$2_mitsuba_ref.exr" |
    python3 -c "import json,sys; print('%.6f' % json.load(sys.stdin)['relmse'])"; }
secs() { python3 -c "import json,sys; print('%.3f' % json.load(open(sys.argv[1]))['t_render'])" "$1"; }
for s in $SCENES; do
  for r in $(seq "$R"); do
    o=$PEERS/out/${s}_pair_mi
    "$PY" "$PEERS/adapters/mitsuba_render.py" "$PEERS/scenes/$s.json" --variant llvm_ad_rgb --spp "$SPP" \
        --threads 2 --seed "$r" --out "$o" --timing "$o.json" >/dev/null 2>&1
    line="$s round $r | mitsuba $(secs "$o.json") s, relMSE $(rel "$o.exr" "$s")"
    for g in "$@"; do
      o=$PEERS/out/${s}_pair_glint
      python3 "$HERE/glint_adapter.py" "$PEERS/scenes/$s.json" --spp "$SPP" --threads 2 --seed "$r" \
          --out "$o" --timing "$o.json" --glint "$g" >/dev/null 2>&1
      line="$line | $(basename "$g") $(secs "$o.json") s, relMSE $(rel "$o.exr" "$s")"
    done
    echo "$line"
  done
done
