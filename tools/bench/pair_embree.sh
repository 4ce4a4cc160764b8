#!/usr/bin/env bash
# Paired, alternating ray-casting runs: Embree 3.13 (embree_ref --apis 1) and one or more glint
# binaries on the shared benchmark's twelve cells, R rounds per cell; prints one markdown row
# per cell with the median Mrays/s of each and glint / Embree ratios (range over the rounds).
#
#   tools/bench/pair_embree.sh [-r ROUNDS] [-t THREADS] GLINT [GLINT_BEFORE]
#
# Needs the data and binaries of ../shared/bench (its README: gen.py --out $OUT/data,
# build_embree_ref.sh -> $OUT/bin); OUT defaults to /tmp/rtbench as there. With two glint
# binaries the row also gives the first against the second (after / before).
set -euo pipefail
R=3; TH=1
while getopts "r:t:" o; do case $o in r) R=$OPTARG ;; t) TH=$OPTARG ;; *) exit 2 ;; esac; done
shift $((OPTIND - 1))
[ $# -ge 1 ] || { echo "usage: $0 [-r ROUNDS] [-t THREADS] GLINT [GLINT_BEFORE]" >&2; exit 2; }
OUT=${OUT:-/tmp/rtbench}; B=$OUT/bin; D=$OUT/data
[ -x "$B/embree_ref" ] || { echo "no $B/embree_ref: build it with ../shared/bench/build_embree_ref.sh" >&2; exit 1; }
SCENES=${SCENES:-"spheres-1000 spheres-1000000 mesh-displaced bunny"}
SETS=${SETS:-"primary diffuse shadow"}
mrays() { sed -nE 's/^trace .*median +([0-9.]+).*cpu-util=([0-9.]+).*/\1 \2/p' | head -1; }
echo "| scene | set | Embree | glint | glint / Embree (range) |$([ $# -ge 2 ] && echo " before | before / Embree | after / before |") min cpu-util |"
for s in $SCENES; do for set in $SETS; do
  es=""; gs=""; bs=""; us=""
  for _ in $(seq "$R"); do
    e=$("$B/embree_ref" "$D/$s.scn" "$D/$s.$set.ray" --apis 1 --threads "$TH" --reps 5 2>&1 | mrays)
    g=$("$1" bench rays "$D/$s.scn" "$D/$s.$set.ray" --threads "$TH" --stats-max-rays 0 --build-reps 1 2>&1 | mrays)
    es="$es ${e% *}"; gs="$gs ${g% *}"; us="$us ${e#* } ${g#* }"
    if [ $# -ge 2 ]; then
      b=$("$2" bench rays "$D/$s.scn" "$D/$s.$set.ray" --threads "$TH" --stats-max-rays 0 --build-reps 1 2>&1 | mrays)
      bs="$bs ${b% *}"; us="$us ${b#* }"
    fi
  done
  python3 - "$s" "$set" "$es" "$gs" "$bs" "$us" <<'PY'
import statistics as st, sys
s, set_, es, gs, bs, us = sys.argv[1:]
f = lambda x: [float(v) for v in x.split()]
es, gs, bs, us = f(es), f(gs), f(bs), f(us)
E, G = st.median(es), st.median(gs)
rat = [g / e for g, e in zip(gs, es)]
row = f"| {s} | {set_} | {E:.2f} | {G:.2f} | {G / E:.2f}x ({min(rat):.2f}-{max(rat):.2f}) |"
if bs:
    Bm = st.median(bs)
    row += f" {Bm:.2f} | {Bm / E:.2f}x | {G / Bm:.2f}x |"
print(row + f" {min(us):.2f} |")
PY
done; done
