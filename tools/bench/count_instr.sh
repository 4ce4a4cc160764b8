#!/usr/bin/env bash
# Instructions per camera path of one or more glint binaries on the peers' canonical scenes,
# counted by valgrind's cachegrind: a profile that other load on the machine does not change
# (unlike timings). 64 spp on a 32 x 32 film, 1 thread (65,536 paths); the count includes
# loading the scene (about 13 M instructions, under 2 %).
#
#   PEERS=/path/to/peers tools/bench/count_instr.sh GLINT [GLINT ...]
#
# Two binaries whose images differ trace different paths, so their counts differ by the
# paths' lengths too (about 1 % here); compare binaries that give the same image, or read
# differences under 1-2 % as noise. For the split by function, run the printed command
# under `valgrind --tool=callgrind` and read it with `callgrind_annotate --inclusive=yes`.
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: PEERS=DIR $0 GLINT [GLINT ...]" >&2; exit 2; }
: "${PEERS:?set PEERS to a copy of ../shared/peers}"
command -v valgrind >/dev/null || { echo "valgrind is not installed (apt-get install valgrind)" >&2; exit 1; }
# shellcheck source=peers_scene.sh
. "$(dirname "$0")/peers_scene.sh"
for s in $SCENES; do
  peers_scene "$s" "$1" "$W"
  for b in "$@"; do
    n=$(valgrind --tool=cachegrind --cache-sim=no --cachegrind-out-file=/dev/null "$b" render "$XML" \
          --integrator path --spp 64 --threads 1 --seed 3 --max-depth "$DEPTH" --width 32 --height 32 \
          --filter box -o "$W/$s-$(basename "$b").pfm" 2>&1 | sed -nE 's/.*I +refs: +([0-9,]+).*/\1/p' | tr -d ,)
    echo "$s $(basename "$b"): $n instructions, $((n / 65536)) per path"
  done
done
