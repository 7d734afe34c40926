#!/usr/bin/env bash
# The pictures of docs/foxglove.md: sessions recorded with `kudaku-record -o FILE.mcap` (its
# defaults: the derived scene channels at 30 Hz), drawn from their foxglove/bodies and
# foxglove/tools messages alone by kudaku-scene-png (kudaku's own renderer; Foxglove's app
# cannot run here).
#   1. the live demo (scripts/demo.sh's scene and poke), at the deepest point of a poke
#   2. config/scenes/classes/crush.yaml (a ball dropped on the floor: yielded springs, red)
#   3. config/scenes/classes/smash.yaml (broken springs: not drawn, fragments)
#
#   scripts/foxglove_pictures.sh [OUT_DIR=docs/images]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${KUDAKU_BUILD_DIR:-$root/build}
dest=${1:-$root/docs/images}
domain=${KUDAKU_DOMAIN:-44}
work=$(mktemp -d /tmp/kudaku-foxglove-pictures.XXXXXX)
export CYCLONEDDS_URI="file://$root/config/cyclonedds.xml"
server="$build/server/app/kudaku-server"
tool="$build/client_examples/tool/kudaku-tool"
record="$build/client_examples/recorder/kudaku-record"
png="$build/client_examples/foxglove/kudaku-scene-png"
for b in "$server" "$tool" "$record" "$png"; do
  [ -x "$b" ] || { echo "foxglove_pictures: $b is missing; build first (scripts/setup.sh)" >&2; exit 1; }
done
cd "$root"

# session NAME SCENE SECONDS [TOOL ARGS...]: a server on SCENE, recorded from a reset.
session() {
  local name=$1 scene=$2 seconds=$3
  shift 3
  "$server" -c config/server.yaml --scene "$scene" --domain "$domain" > "$work/$name-server.txt" 2>&1 &
  local srv=$!
  "$record" --domain "$domain" --reset --duration "$seconds" -q -o "$work/$name.mcap" \
    > "$work/$name-record.txt" 2>&1 &
  local rec=$!
  if [ $# -gt 0 ]; then
    "$tool" --domain "$domain" --tool-id 1 --wait-server 20 -q --duration "$seconds" "$@" \
      > "$work/$name-tool.txt" 2>&1 || true
  fi
  wait "$rec"
  kill -TERM "$srv"; wait "$srv" || true
  tail -4 "$work/$name-record.txt"
}

session poke config/scenes/poke.yaml 5 poke --start 0.0021 -0.0013 0.07 \
  --target 0.0021 -0.0013 0.049 --depth 0.03 --speed 0.02 --dwell 1.0 --pause 0.3 --repeat 1
session crush config/scenes/classes/crush.yaml 2
session smash config/scenes/classes/smash.yaml 2

"$png" "$work/poke.mcap" -o "$dest/foxglove_poke.png" --at 2.0 --elevation 20
"$png" "$work/crush.mcap" -o "$dest/foxglove_crush.png" --at 0.6
"$png" "$work/smash.mcap" -o "$dest/foxglove_smash.png" --at 0.6
echo "foxglove_pictures: recordings in $work"
