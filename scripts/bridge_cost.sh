#!/usr/bin/env bash
# What kudaku-bridge and a connected client cost the server, in one server run
# (docs/foxglove.md, "What the bridge costs the server").
#
# kudaku-server (SCHED_FIFO at PRIORITY on CPU 1, config/server.yaml, poke.yaml) serves a
# kudaku-tool poking the block at 1 kHz through five phases of PHASE seconds each:
#   without     no bridge
#   idle        kudaku-bridge running, no client connected
#   scene       a client subscribed to the derived scene channels only (what Foxglove's 3D
#               panel shows: foxglove/bodies, foxglove/tools, foxglove/tf)
#   everything  a client subscribed to every channel (tests/bridge/check_bridge.cjs subscribe:
#               Foxglove's @foxglove/ws-protocol client, decoding everything)
#   after       the bridge stopped again
# The server's loop histograms of each phase come from its kudaku/LoopStats (recorded by a
# kudaku-record of that topic alone, 1 Hz), differenced at the phase boundaries. cyclictest runs
# on CPU 0 during each phase, beside the tool, the recorder, the bridge and the client, as the
# machine's own wake-up latency for comparison. Everything but the server runs on CPU 0.
#
#   scripts/bridge_cost.sh [PHASE=30] [PRIORITY=80]   (as root; node and npm for the client)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${KUDAKU_BUILD_DIR:-$root/build}
phase=${1:-30}
prio=${2:-80}
domain=${KUDAKU_DOMAIN:-43}
out=$(mktemp -d /tmp/kudaku-bridge-cost.XXXXXX)
export CYCLONEDDS_URI="file://$root/config/cyclonedds.xml"
node_prefix="$build/scripts-node"

server="$build/server/app/kudaku-server"
tool="$build/client_examples/tool/kudaku-tool"
record="$build/client_examples/recorder/kudaku-record"
bridge="$build/client_examples/bridge/kudaku-bridge"
for b in "$server" "$tool" "$record" "$bridge"; do
  [ -x "$b" ] || { echo "bridge_cost: $b is missing; build first (scripts/setup.sh)" >&2; exit 1; }
done
command -v cyclictest >/dev/null || { echo "bridge_cost: cyclictest is missing (apt-get install rt-tests)" >&2; exit 1; }
if [ ! -f "$node_prefix/node_modules/@foxglove/ws-protocol/package.json" ]; then
  echo "bridge_cost: installing the client's npm packages into $node_prefix"
  npm install --prefix "$node_prefix" --no-audit --no-fund @mcap/core@2.2.2 \
    @foxglove/omgidl-parser@1.1.0 @foxglove/omgidl-serialization@1.0.3 @foxglove/schemas@2.1.0 \
    @foxglove/ws-protocol@0.8.0 ws@8.18.3 > "$out/npm.txt" 2>&1
fi
export NODE_PATH="$node_prefix/node_modules"

# Percentiles from cyclictest's histogram (lines "latency_us count", one thread).
hist_pct() {
  awk -v q="$2" '/^[0-9]+[ \t]+[0-9]+/ { n[$1+0] = $2; total += $2 }
    END { need = q * total; acc = 0; for (us = 0; us in n || us < 100000; us++) {
            if (us in n) { acc += n[us]; if (acc >= need) { print us; exit } } } }' "$1"
}
cyclic() {  # phase name: cyclictest on CPU 0 for the phase
  cyclictest -p "$prio" -i 1000 -D "${phase}s" -a 0 -t 1 -m -q -h 20000 > "$out/cyclictest-$1.txt" 2>&1
}
now() { date +%s%N; }

cd "$root"
echo "bridge_cost: 5 x ${phase} s, server SCHED_FIFO ${prio} on CPU 1; output in $out"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
ticks=$(( (5 * phase + 30) * 1000 ))
"$server" -c config/server.yaml --priority "$prio" --cpu 1 --mlock --domain "$domain" \
  --ticks "$ticks" --log-level warn > "$out/server.txt" 2>&1 &
srv=$!
taskset -c 0 "$tool" --domain "$domain" --tool-id 1 --wait-server 10 --duration $((5 * phase + 25)) \
  -q poke --start 0.0021 -0.0013 0.07 --target 0.0021 -0.0013 0.049 --depth 0.004 --speed 0.02 \
  --dwell 0.3 --repeat 100000 > "$out/tool.txt" 2>&1 &
tl=$!
taskset -c 0 "$record" --domain "$domain" --topics LoopStats --no-scene -q -o "$out/loopstats.mcap" \
  > "$out/record.txt" 2>&1 &
rec=$!
sleep 3

phases=()
measure() {  # name: one phase, cyclictest beside it
  local a b
  a=$(now); cyclic "$1"; b=$(now)
  phases+=("$1:$a:$b")
}

measure without

taskset -c 0 "$bridge" --domain "$domain" --port 0 -q --json "$out/bridge.json" \
  > "$out/bridge.txt" 2>&1 &
br=$!
for _ in $(seq 100); do grep -q 'ws://' "$out/bridge.txt" 2>/dev/null && break; sleep 0.05; done
url=$(grep -o 'ws://[^ ]*' "$out/bridge.txt" | head -1)
sleep 2
measure idle

taskset -c 0 node "$root/tests/bridge/check_bridge.cjs" watch "$url" $((phase + 3)) foxglove/ \
  > "$out/client-scene.txt" 2>&1 &
cl=$!
sleep 2  # the bridge opens the readers the scene needs; discovery
measure scene
wait "$cl" || echo "bridge_cost: the scene client failed (see $out/client-scene.txt)"

taskset -c 0 node "$root/tests/bridge/check_bridge.cjs" subscribe "$url" $((phase + 3)) 30 \
  > "$out/client.txt" 2>&1 &
cl=$!
sleep 2
measure everything
wait "$cl" || echo "bridge_cost: the client failed (see $out/client.txt)"
kill -INT "$br"; wait "$br" || true
sleep 2

measure after
kill -INT "$rec"; wait "$rec" || true
kill -INT "$tl" 2>/dev/null; wait "$tl" 2>/dev/null || true
kill -TERM "$srv" 2>/dev/null; wait "$srv" 2>/dev/null || true

echo
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "server loop per phase [us] (bucket upper edges, as the server's own summary):"
node "$root/scripts/bridge_cost.cjs" "$out/loopstats.mcap" "${phases[@]}" | sed 's/^/  /'
echo "cyclictest on CPU 0 [us]:"
for p in without idle scene everything after; do
  f="$out/cyclictest-$p.txt"
  printf "  %-12s p50 %5s  p99 %5s  max %5s\n" "$p" "$(hist_pct "$f" 0.50)" "$(hist_pct "$f" 0.99)" \
    "$(grep -oE 'Max Latencies: *[0-9]+' "$f" | grep -oE '[0-9]+$' | sed 's/^0*\([0-9]\)/\1/')"
done
echo "the clients:"
sed 's/^/  scene: /' "$out/client-scene.txt" | cut -c1-300
sed 's/^/  everything: /' "$out/client.txt" | cut -c1-400
echo "the bridge's clients (sent, dropped):"
grep -E '^\s+[0-9]+ +127' "$out/bridge.txt" | sed 's/^/  /' || true
