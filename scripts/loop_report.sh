#!/usr/bin/env bash
# The real-time loop beside cyclictest, in one run (docs/server.md, "Loop figures").
#
# 1. kudaku-server serves one tool (kudaku-tool poking the block of config/scenes/poke.yaml at
#    1 kHz) for DURATION seconds, SCHED_FIFO at PRIORITY on CPU 1, while cyclictest runs at the
#    same priority and period on CPU 0 (the other CPU, so that neither delays the other).
# 2. The server steps each of the paper's scenes (drop, pattern_a..d) for SCENE_SECONDS each at
#    the same priority, to show the compute time of the paper's scenes against the period.
# Prints wake-up lateness and compute percentiles side by side, and the ratio to cyclictest.
#
#   scripts/loop_report.sh [DURATION=60] [PRIORITY=80] [SCENE_SECONDS=10]   (as root)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${KUDAKU_BUILD_DIR:-$root/build}
duration=${1:-60}
prio=${2:-80}
scene_s=${3:-10}
domain=${KUDAKU_DOMAIN:-42}
out=$(mktemp -d /tmp/kudaku-loop.XXXXXX)
export CYCLONEDDS_URI="file://$root/config/cyclonedds.xml"

server="$build/server/app/kudaku-server"
tool="$build/client_examples/tool/kudaku-tool"
for b in "$server" "$tool"; do
  [ -x "$b" ] || { echo "loop_report: $b is missing; build first (scripts/setup.sh)" >&2; exit 1; }
done
command -v cyclictest >/dev/null || { echo "loop_report: cyclictest is missing (apt-get install rt-tests)" >&2; exit 1; }

# Percentiles from cyclictest's histogram (lines "latency_us count", one thread).
hist_pct() {
  awk -v q="$2" '/^[0-9]+[ \t]+[0-9]+/ { n[$1+0] = $2; total += $2 }
    END { need = q * total; acc = 0; for (us = 0; us in n || us < 100000; us++) {
            if (us in n) { acc += n[us]; if (acc >= need) { print us; exit } } } }' "$1"
}

echo "loop_report: ${duration} s, SCHED_FIFO priority ${prio}, period 1 ms; output in $out"
cyclictest -p "$prio" -i 1000 -D "${duration}s" -a 0 -t 1 -m -q -h 20000 > "$out/cyclictest.txt" 2>&1 &
ct_pid=$!
"$server" --priority "$prio" --cpu 1 --mlock --domain "$domain" --ticks $((duration * 1000)) \
  --log-level warn > "$out/server.txt" 2>&1 &
srv_pid=$!
"$tool" --domain "$domain" --tool-id 1 --wait-server 10 --duration "$((duration - 1))" \
  --json "$out/tool.json" poke --start 0.0021 -0.0013 0.07 --target 0.0021 -0.0013 0.049 \
  --depth 0.004 --speed 0.02 --dwell 0.3 --repeat 100000 > "$out/tool.txt" 2>&1 || true
wait "$srv_pid" || true
wait "$ct_pid" || true

ct_p50=$(hist_pct "$out/cyclictest.txt" 0.50)
ct_p99=$(hist_pct "$out/cyclictest.txt" 0.99)
ct_max=$(grep -oE 'Max Latencies: *[0-9]+' "$out/cyclictest.txt" | grep -oE '[0-9]+$' | head -1 | sed 's/^0*\([0-9]\)/\1/')
lat=$(grep -m1 'wake lateness' "$out/server.txt" || true)
cmp=$(grep -m1 'tick compute' "$out/server.txt" || true)
num() { echo "$1" | grep -oE "$2 [0-9.]+" | grep -oE '[0-9.]+$' | head -1; }
s_p50=$(num "$lat" p50); s_p99=$(num "$lat" p99); s_max=$(num "$lat" max)
c_p50=$(num "$cmp" p50); c_p99=$(num "$cmp" p99)

echo
echo "wake-up lateness [us]     p50      p99      max"
printf "  cyclictest (CPU 0) %8s %8s %8s\n" "$ct_p50" "$ct_p99" "$ct_max"
printf "  kudaku-server (1)  %8s %8s %8s\n" "$s_p50" "$s_p99" "$s_max"
if [ -n "$s_p99" ] && [ -n "$ct_p99" ]; then
  awk -v s="$s_p99" -v c="$ct_p99" 'BEGIN { printf "  server p99 - cyclictest p99 = %.0f us (aim: within 50 us)\n", s - c }'
fi
echo "tick compute [us]: p50 $c_p50, p99 $c_p99 (period 1000 us; aim p99 < 250 us)"
echo "server:"; sed 's/^/  /' "$out/server.txt" | grep -E "ticks|lateness|compute|overruns" || true
echo "tool (kudaku-tool poking at 1 kHz):"
"$tool" --help >/dev/null 2>&1 && sed -n '/commands:/,/flags:/p' "$out/tool.txt" | sed 's/^ */  /' || true

echo
echo "the paper's scenes, ${scene_s} s each, compute per tick [us] (no tool client):"
for s in drop pattern_a pattern_b pattern_c pattern_d; do
  "$server" --priority "$prio" --cpu 1 --mlock --domain "$domain" --ticks $((scene_s * 1000)) \
    --scene "$root/config/scenes/$s.yaml" --log-level warn > "$out/server_$s.txt" 2>&1 || true
  printf "  %-10s %s\n" "$s" "$(grep -m1 'tick compute' "$out/server_$s.txt" | sed 's/^ *//')"
done
