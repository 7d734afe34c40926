#!/usr/bin/env bash
# README command (1): set up and build, then the live demo: kudaku-server steps the demo scene
# (config/scenes/demo.yaml: a capsule tool above a firm, brittle block clamped to the table) at
# 1 kHz, and kudaku-tool plays a hand holding a Touch (--hand stiff: the closed-loop hand model of
# docs/haptics.md) that pokes the block until it dents, cracks and breaks (about 1.5 N, then a
# drop of about 90 % within 20 ms); the scene is reset between pokes. The live status line shows
# the force, contacts, latency and names the events (contact, dent, crack, broken pieces).
# Ctrl-C ends both cleanly; then the tool's summary (ending with the force-depth PNG of the
# first poke, build/demo-force-depth.png) and the server's loop statistics are printed.
# Arguments go to kudaku-server (e.g. --priority 80 --mlock).
#
#   bash scripts/demo.sh --secure   the same over DDS Security (docs/safety.md): identities made
#                                   in build/security on first use, config/cyclonedds-secure.xml,
#                                   the server as "server", the tool's commands as "device" and
#                                   its resets between pokes as "operator" (--control-identity)
#   bash scripts/demo.sh --crown    the tool pokes a tooth crown carved from a mesh file instead
#                                   of the block (config/scenes/crown_demo.yaml, docs/scenes.md,
#                                   "Meshes"); may follow --secure
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
secure=0
if [ "${1:-}" = "--secure" ]; then
  secure=1
  shift
fi
scene="$root/config/scenes/demo.yaml"
# The tool's poke: from its start 3 mm above the body's contact, 15 mm past that at 1 cm/s.
poke_start=(0.0021 -0.0013 0.062)
poke_target=(0.0021 -0.0013 0.059)
if [ "${1:-}" = "--crown" ]; then
  scene="$root/config/scenes/crown_demo.yaml"
  poke_start=(0.0201 0.016 0.0865)
  poke_target=(0.0201 0.016 0.0835)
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
  # Only the operator may write SimControlRequest (docs/safety.md, "Who may be on the domain"):
  # the tool's resets go out from a second participant under the operator identity.
  tool_control=(--control-identity operator)
  mode="DDS Security (identities in $KUDAKU_SECURITY_DIR)"
else
  dds_config="$root/config/cyclonedds.xml"
  server_env=(env)
  tool_env=(env)
  tool_control=()
  mode="loopback DDS"
fi
export CYCLONEDDS_URI="file://$dds_config"

echo "kudaku demo: kudaku-server on DDS domain $domain, $mode (log: $log); Ctrl-C to stop"
"${server_env[@]}" "$build/server/app/kudaku-server" --domain "$domain" --dds-config "$dds_config" \
  --scene "$scene" "$@" \
  > "$log" 2>&1 &
server=$!
# The tool: tool_id 1 is the tool body of the scene, 3 mm above the body's contact. The hand aims
# 15 mm past that at 1 cm/s; the grip's spring and the body's resistance decide how deep it gets.
"${tool_env[@]}" "$build/client_examples/tool/kudaku-tool" --domain "$domain" --tool-id 1 --wait-server 20 \
  --hand stiff --reset-between "${tool_control[@]}" --force-depth "$build/demo-force-depth.png" \
  poke --start "${poke_start[@]}" --target "${poke_target[@]}" --depth 0.015 --speed 0.01 \
  --dwell 0.3 --pause 1.0 --repeat 1000000 &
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
