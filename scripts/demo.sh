#!/usr/bin/env bash
# README command (1): set up and build, then the live demo: kudaku-server steps the default scene
# (config/scenes/poke.yaml: a capsule tool above a block on the floor) at 1 kHz, and kudaku-tool
# plays a haptic device poking the block, with a live status line (commanded position, force,
# contacts, feedback rate, latency). Ctrl-C ends both cleanly; then the tool's summary and the
# server's loop statistics are printed. Arguments go to kudaku-server (e.g. --priority 80 --mlock).
#
#   bash scripts/demo.sh --secure   the same over DDS Security (docs/safety.md): identities made
#                                   in build/security on first use, config/cyclonedds-secure.xml,
#                                   the server as "server" and the tool as "device"
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
secure=0
if [ "${1:-}" = "--secure" ]; then
  secure=1
  shift
fi
"$root/scripts/setup.sh"
build=${KUDAKU_BUILD_DIR:-$root/build}
domain=${KUDAKU_DOMAIN:-0}
log=$(mktemp /tmp/kudaku-server.XXXXXX.log)
if [ "$secure" -eq 1 ]; then
  export KUDAKU_SECURITY_DIR=${KUDAKU_SECURITY_DIR:-$build/security}
  [ -f "$KUDAKU_SECURITY_DIR/governance.p7s" ] || bash "$root/scripts/security/make-identities.sh" "$KUDAKU_SECURITY_DIR"
  # Debian installs Cyclone's security plugins outside the library path: find them.
  auth=$(dpkg -L libddsc0debian 2>/dev/null | grep '/libdds_security_auth.so$' | head -n1 || true)
  [ -n "$auth" ] && export KUDAKU_DDS_SECURITY_LIBS=${KUDAKU_DDS_SECURITY_LIBS:-$(dirname "$auth")}
  dds_config="$root/config/cyclonedds-secure.xml"
  server_env=(env KUDAKU_IDENTITY=server)
  tool_env=(env KUDAKU_IDENTITY=device)
  mode="DDS Security (identities in $KUDAKU_SECURITY_DIR)"
else
  dds_config="$root/config/cyclonedds.xml"
  server_env=(env)
  tool_env=(env)
  mode="loopback DDS"
fi
export CYCLONEDDS_URI="file://$dds_config"

echo "kudaku demo: kudaku-server on DDS domain $domain, $mode (log: $log); Ctrl-C to stop"
"${server_env[@]}" "$build/server/app/kudaku-server" --domain "$domain" --dds-config "$dds_config" "$@" \
  > "$log" 2>&1 &
server=$!
# The tool: tool_id 1 is the tool body of poke.yaml; its tip is 21 mm above the block.
"${tool_env[@]}" "$build/client_examples/tool/kudaku-tool" --domain "$domain" --tool-id 1 --wait-server 20 \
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
