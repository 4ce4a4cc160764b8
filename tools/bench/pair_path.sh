#!/usr/bin/env bash
# Paired, alternating path-tracing runs of two or more glint binaries on the peers'
# canonical scenes (1 thread by default), for a machine that other work shares: each run's
# user CPU seconds (GNU time) for the same render; prints every round and the medians, and
# says whether each binary's image equals the first binary's, byte for byte.
#
#   PEERS=/path/to/peers tools/bench/pair_path.sh [-r ROUNDS] [-s SPP] [-t THREADS] GLINT GLINT [...]
#
# PEERS: a copy of ../shared/peers (only its scenes/ are read; no venv needed). The scenes
# are converted by tools/peers/glint_adapter.py once, by the first binary.
set -euo pipefail
R=3; SPP=16; TH=1
while getopts "r:s:t:" o; do case $o in r) R=$OPTARG ;; s) SPP=$OPTARG ;; t) TH=$OPTARG ;; *) exit 2 ;; esac; done
shift $((OPTIND - 1))
[ $# -ge 2 ] || { echo "usage: PEERS=DIR $0 [-r ROUNDS] [-s SPP] [-t THREADS] GLINT GLINT [...]" >&2; exit 2; }
: "${PEERS:?set PEERS to a copy of ../shared/peers}"
# shellcheck source=peers_scene.sh
. "$(dirname "$0")/peers_scene.sh"
for s in $SCENES; do
  peers_scene "$s" "$1" "$W"
  declare -A res=()
  for _ in $(seq "$R"); do
    for b in "$@"; do
      n=$(basename "$b")
      /usr/bin/time -f %U -o "$W/t" "$b" render "$XML" --integrator path --spp "$SPP" --threads "$TH" \
          --seed 1 --max-depth "$DEPTH" --filter box -o "$W/$s-$n.pfm" >/dev/null 2>&1
      res[$b]="${res[$b]:-} $(cat "$W/t")"
    done
  done
  first=$W/$s-$(basename "$1").pfm
  for b in "$@"; do
    n=$(basename "$b")
    med=$(printf '%s\n' ${res[$b]} | sort -n | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}')
    same=$(cmp -s "$first" "$W/$s-$n.pfm" && echo same || echo differs)
    echo "$s $n: $med s [${res[$b]} ] image $same"
  done
  unset res
done
