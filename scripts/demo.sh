#!/usr/bin/env bash
# README command (1): set up and build, then the live demo: kudaku-server steps the default scene
# (config/scenes/poke.yaml: a capsule tool above a block on the floor) at 1 kHz, and kudaku-tool
# plays a haptic device poking the block, with a live status line (commanded position, force,
# contacts, feedback rate, latency). Ctrl-C ends both cleanly; then the tool's summary and the
# server's loop statistics are printed. Arguments go to kudaku-server (e.g. --priority 80 --mlock).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh"
build=${KUDAKU_BUILD_DIR:-$root/build}
export CYCLONEDDS_URI="file://$root/config/cyclonedds.xml"
domain=${KUDAKU_DOMAIN:-0}
log=$(mktemp /tmp/kudaku-server.XXXXXX.log)

echo "kudaku demo: kudaku-server on DDS domain $domain (log: $log); Ctrl-C to stop"
"$build/server/app/kudaku-server" --domain "$domain" "$@" > "$log" 2>&1 &
server=$!
# The tool: tool_id 1 is the tool body of poke.yaml; its tip is 21 mm above the block.
"$build/client_examples/tool/kudaku-tool" --domain "$domain" --tool-id 1 --wait-server 20 \
  poke --start 0.0021 -0.0013 0.07 --target 0.0021 -0.0013 0.049 --depth 0.005 --speed 0.02 \
  --dwell 0.5 --pause 0.3 --repeat 1000000 &
tool=$!

stopped=0
finish() {
  [ "$stopped" -eq 1 ] && return
  stopped=1
  kill -INT "$tool" 2>/dev/null || true
  wait "$tool" 2>/dev/null || true
  kill -TERM "$server" 2>/dev/null || true
  wait "$server" 2>/dev/null || true
  echo
  sed -n '/^kudaku-server:/,$p' "$log"
}
trap 'finish; exit 0' INT TERM
rc=0
wait "$tool" || rc=$?
finish
# The tool ended on its own (an error such as no server): pass its exit code on.
[ "$rc" -eq 130 ] && rc=0
exit "$rc"
