#!/usr/bin/env bash
# Paired, alternating ray-casting runs of two or more glint binaries (no Embree), for a
# machine that other work shares: each run's median Mrays/s is divided by its cpu-util
# (Mrays per CPU-second), and the median over R rounds is printed per set and binary,
# with every round's value.
#
#   tools/bench/pair_glint.sh [-r ROUNDS] [-t THREADS] GLINT GLINT [...]
#
# SETS: scene.set names (default: all twelve of ../shared/bench); data as in
# ../shared/bench/README.md under $OUT/data (OUT defaults to /tmp/rtbench, as there).
set -euo pipefail
R=3; TH=1
while getopts "r:t:" o; do case $o in r) R=$OPTARG ;; t) TH=$OPTARG ;; *) exit 2 ;; esac; done
shift $((OPTIND - 1))
[ $# -ge 2 ] || { echo "usage: $0 [-r ROUNDS] [-t THREADS] GLINT GLINT [...]" >&2; exit 2; }
OUT=${OUT:-/tmp/rtbench}; D=$OUT/data
[ -d "$D" ] || { echo "no $D: generate the data with ../shared/bench/gen.py --out $D" >&2; exit 1; }
all=""
for s in spheres-1000 spheres-1000000 mesh-displaced bunny; do
  for set in primary diffuse shadow; do all="$all $s.$set"; done
done
SETS=${SETS:-$all}
per_cpu() { sed -nE 's/^trace .*median +([0-9.]+).*cpu-util=([0-9.]+).*/\1 \2/p' | head -1 | awk '{printf "%.3f", $1 / $2}'; }
for s in $SETS; do
  scene=${s%.*}
  declare -A res=()
  for _ in $(seq "$R"); do
    for b in "$@"; do
      v=$("$b" bench rays "$D/$scene.scn" "$D/$s.ray" --threads "$TH" --stats-max-rays 0 --build-reps 1 2>&1 | per_cpu)
      res[$b]="${res[$b]:-} $v"
    done
  done
  for b in "$@"; do
    med=$(printf '%s\n' ${res[$b]} | sort -n | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}')
    echo "$s $(basename "$b"): $med [${res[$b]} ]"
  done
  unset res
done
