# Sourced by pair_path.sh and count_instr.sh: converts one of the peers' canonical scenes to
# a glint scene file with tools/peers/glint_adapter.py.
#
#   peers_scene SCENE GLINT DIR   sets XML (the scene file written in DIR) and DEPTH (its max_depth)
#
# Sourcing it also sets SCENES (default: the peers' three) and W, a scratch directory removed
# on exit.
SCENES=${SCENES:-"cornell seed-spheres many-spheres"}
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
peers_scene() {
  local s=$1 glint=$2 dir=$3 tools
  tools=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
  python3 "$tools/peers/glint_adapter.py" "$PEERS/scenes/$s.json" --spp 1 --threads 1 --seed 1 \
      --out "$dir/$s-conv" --timing "$dir/$s-conv.json" --glint "$glint" >/dev/null 2>&1
  XML=$dir/$s-conv.xml
  [ -f "$XML" ] || { echo "the adapter wrote no $XML" >&2; exit 1; }
  DEPTH=$(python3 -c "import json,sys; print(int(json.load(open(sys.argv[1]))['integrator']['max_depth']))" "$PEERS/scenes/$s.json")
}
