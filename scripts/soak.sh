#!/usr/bin/env bash
# The soak (docs/safety.md, "Soak"): kudaku-server with BodyState every tick, the demo's motion
# (kudaku-tool poking the block), a recorder (kudaku-record) and a viewer-less subscriber
# (kudaku-snapshot, a picture every 10 s) for MINUTES minutes, over loopback DDS. Measured:
# the server's resident memory every 5 s (its growth after the warm-up), the heap calls of the
# tick thread (kudaku-server-probed counts them), overruns and drops of every process.
#
#   bash scripts/soak.sh MINUTES [--out DIR] [--keep] [--heap strict|report] [--rt]
#
# --rt (as root) runs the server's tick thread at SCHED_FIFO 80 on CPU 1 (KUDAKU_SOAK_CPU) with its
# memory locked, and the device client (kudaku-tool) at SCHED_FIFO 70 on the other CPU, as a lab
# deployment would (docs/deploy.md); without it both are SCHED_OTHER.
# KUDAKU_ALLOC_PROBE_TRACE=after-mark in the environment: the server log gets the stack of every
# heap call the tick makes after the warm-up (to find where it comes from).
# DIR (default build/soak) gets rss.csv, each process's log and summary, and soak.txt (the
# figures). The recording is deleted at the end unless --keep. Exit 0 when the memory stayed flat
# after the warm-up (growth <= KUDAKU_SOAK_MAX_GROWTH_KB, default 8192 kB), every process ran to
# the end, the device received feedback for at least 90 % of the ticks and the subscriber drew,
# and (with --heap strict, the default) the tick made no heap call after the warm-up; 1
# otherwise. --heap report only reports the tick's heap calls. The heap calls of the publisher,
# control plane and output threads are counted and reported either way, never held to zero (they
# are not the tick; docs/safety.md, "Heap calls in the tick"). ctest's 60 s run is strict. Uses an existing build
# (KUDAKU_BUILD_DIR, default build/; scripts/test.sh builds it) and the DDS domain KUDAKU_DOMAIN
# (default 0). For a timed run on a shared machine hold the lock: flock /work/wt/measure.lock ...
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${KUDAKU_BUILD_DIR:-$root/build}
domain=${KUDAKU_DOMAIN:-0}
max_growth_kb=${KUDAKU_SOAK_MAX_GROWTH_KB:-8192}
usage() { echo "usage: bash scripts/soak.sh MINUTES [--out DIR] [--keep] [--heap strict|report] [--rt]" >&2; exit 2; }
[ $# -ge 1 ] || usage
minutes=$1
shift
[[ "$minutes" =~ ^[0-9]+([.][0-9]+)?$ ]] || usage
out="$build/soak"
keep=0
heap=strict
rt=()
tool_rt=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --keep) keep=1; shift ;;
    --rt) rt=(--priority 80 --cpu "${KUDAKU_SOAK_CPU:-1}" --mlock)
          tool_rt=(chrt -f 70 taskset -c "$(( ${KUDAKU_SOAK_CPU:-1} == 0 ? 1 : 0 ))"); shift ;;
    --heap) heap=$2; shift 2; [ "$heap" = strict ] || [ "$heap" = report ] || usage ;;
    *) usage ;;
  esac
done
server_bin="$build/tests/soak/kudaku-server-probed"
for b in "$server_bin" "$build/client_examples/tool/kudaku-tool" "$build/client_examples/recorder/kudaku-record" \
         "$build/client_examples/snapshot/kudaku-snapshot"; do
  [ -x "$b" ] || { echo "soak.sh: $b is missing: build first (bash scripts/test.sh, or ninja -C $build)" >&2; exit 2; }
done
mkdir -p "$out"
rm -rf "$out/snapshots" "$out"/*.log "$out/rss.csv" "$out/soak.mcap"
xml="$root/config/cyclonedds.xml"
seconds=$(awk -v m="$minutes" 'BEGIN { printf "%d", m * 60 }')
# Warm-up: a fifth of the run, at least 15 s and at most 5 min; the growth is measured after it.
warmup=$(awk -v s="$seconds" 'BEGIN { w = s / 5; if (w < 15) w = 15; if (w > 300) w = 300; printf "%d", w }')
common=(--domain "$domain" --dds-config "$xml")

echo "soak: $minutes min on domain $domain (warm-up ${warmup} s${rt[0]+, tick thread SCHED_FIFO 80 on CPU ${KUDAKU_SOAK_CPU:-1}}), results in $out"
"$server_bin" --config "$root/config/server.yaml" "${common[@]}" ${rt[@]+"${rt[@]}"} --state-every 1 --log-level warn \
  > "$out/server.log" 2>&1 &
server=$!
cleanup() {
  for p in ${tool:-} ${recorder:-} ${snap:-}; do kill -INT "$p" 2>/dev/null || true; done
  kill -TERM "$server" 2>/dev/null || true
}
trap cleanup EXIT
${tool_rt[@]+"${tool_rt[@]}"} "$build/client_examples/tool/kudaku-tool" "${common[@]}" --tool-id 1 --wait-server 30 -q \
  --duration "$seconds" --json "$out/tool.json" \
  poke --start 0.0021 -0.0013 0.07 --target 0.0021 -0.0013 0.049 --depth 0.005 --speed 0.02 \
  --dwell 0.5 --pause 0.3 --repeat 1000000 > "$out/tool.log" 2>&1 &
tool=$!
"$build/client_examples/recorder/kudaku-record" "${common[@]}" -q -o "$out/soak.mcap" \
  --duration "$seconds" > "$out/recorder.log" 2>&1 &
recorder=$!
"$build/client_examples/snapshot/kudaku-snapshot" "${common[@]}" --out "$out/snapshots" \
  --every-ticks 10000 --size 320x240 --timeout 60 > "$out/snapshot.log" 2>&1 &
snap=$!

# Resident memory of the server every 5 s.
echo "elapsed_s,rss_kb" > "$out/rss.csv"
start=$(date +%s)
while :; do
  now=$(date +%s)
  elapsed=$((now - start))
  rss=$(awk '/^VmRSS:/ { print $2 }' "/proc/$server/status" 2>/dev/null || echo "")
  [ -n "$rss" ] || { echo "soak: the server is gone after ${elapsed} s" >&2; break; }
  echo "$elapsed,$rss" >> "$out/rss.csv"
  [ "$elapsed" -ge "$seconds" ] && break
  # The end of the warm-up: the heap calls are counted from here on too (every reader has
  # matched; Cyclone's first sends to a new reader allocate once). On a loaded machine the
  # subscriber may still be matching then: the mark waits for its first picture (at most 30 s more).
  if [ "$elapsed" -ge "$warmup" ] && [ -z "${marked:-}" ] &&
     { [ -n "$(ls "$out/snapshots" 2>/dev/null)" ] || [ "$elapsed" -ge $((warmup + 30)) ]; }; then
    kill -USR1 "$server"; marked=1; marked_at=$elapsed
  fi
  if [ -t 1 ]; then printf '\r  %d / %d s, server RSS %d kB ' "$elapsed" "$seconds" "$rss"; fi
  sleep 5
done
[ -t 1 ] && echo

failed=0
wait "$tool" || { echo "soak: kudaku-tool failed ($?)"; failed=1; }
wait "$recorder" || { echo "soak: kudaku-record failed ($?)"; failed=1; }
kill -INT "$snap" 2>/dev/null || true
wait "$snap" 2>/dev/null || true
kill -TERM "$server" 2>/dev/null || true
wait "$server" || { echo "soak: kudaku-server failed ($?)"; failed=1; }
trap - EXIT

# The figures.
summary=$(sed -n '/^kudaku-server:/,$p' "$out/server.log")
heap_calls=$(sed -n 's/.*heap calls in the ticks: \([0-9]*\) allocations, \([0-9]*\) frees.*/\1 \2/p' <<< "$summary")
read -r allocations frees <<< "${heap_calls:-x x}"
heap_after=$(sed -n 's/.*since the mark: \([0-9]*\) allocations, \([0-9]*\) frees.*/\1 \2/p' <<< "$summary")
read -r allocations_after frees_after <<< "${heap_after:-x x}"
# The publisher's and the control plane's threads: counted too, reported, not held to zero (they
# log, build snapshots and write the large samples; they are not real-time).
thread_heap() {  # thread_heap NAME -> "all_allocations all_frees after_allocations after_frees"
  sed -n "s/.*heap calls in the $1 thread: \([0-9]*\) allocations, \([0-9]*\) frees; since the mark: \([0-9]*\) allocations, \([0-9]*\) frees.*/\1 \2 \3 \4/p" <<< "$summary"
}
read -r pub_all_a pub_all_f pub_a pub_f <<< "$(thread_heap publisher)" || true
read -r ctl_all_a ctl_all_f ctl_a ctl_f <<< "$(thread_heap 'control plane')" || true
read -r out_all_a out_all_f out_a out_f <<< "$(thread_heap output)" || true
outputs=$(sed -n 's/^  outputs: \(.*\)/\1/p' <<< "$summary")
pools=$(sed -n 's/^  \(ToolFeedback\|SimStatus\) serdata pool: \(.*\)/\1 \2/p' <<< "$summary" | tr '\n' ';')
ticks=$(sed -n 's/^kudaku-server: \([0-9]*\) ticks.*/\1/p' <<< "$summary")
overruns=$(sed -n 's/.*overruns \([0-9]*\) (\([0-9]*\) slots skipped).*/\1 \2/p' <<< "$summary")
drops=$(grep -o 'write failures [0-9]*, log records dropped [0-9]*, command log write errors [0-9]*' <<< "$summary" || true)
read -r rss_warm rss_end rss_max <<< "$(awk -F, -v w="$warmup" 'NR > 1 && $1 >= w && warm == "" { warm = $2 }
  NR > 1 { last = $2; if ($2 > max) max = $2 } END { print warm, last, max }' "$out/rss.csv")"
growth=$(( ${rss_end:-0} - ${rss_warm:-0} ))
lost=$(python3 -c "import json; j = json.load(open('$out/tool.json')); f = j['feedback']; print(f['received'], f['ticks_lost'], j['force_N']['max'])" 2>/dev/null || echo "? ? ?")
read -r fb_received fb_lost force_max <<< "$lost"
recorded=$(grep -E "messages|dropped|lost" "$out/recorder.log" | tail -n 3 | tr '\n' ' ' || true)
snapshots=$(ls "$out/snapshots" 2>/dev/null | wc -l)
mcap_bytes=$(stat -c %s "$out/soak.mcap" 2>/dev/null || echo 0)
load=$(cut -d' ' -f1-3 /proc/loadavg)
{
  echo "soak: $minutes min on domain $domain, warm-up ${marked_at:-?} s, load average at the end $load"
  echo "  server: $ticks ticks; overruns / slots skipped: ${overruns:-?}; ${drops:-drops ?}"
  echo "  heap calls in the tick thread: ${allocations_after} allocations, ${frees_after} frees after the warm-up (${allocations} and ${frees} in all, the rest when readers matched)"
  echo "  heap calls in the publisher thread: ${pub_a:-?} allocations, ${pub_f:-?} frees after the warm-up (${pub_all_a:-?} and ${pub_all_f:-?} in all)"
  echo "  heap calls in the control plane thread: ${ctl_a:-?} allocations, ${ctl_f:-?} frees after the warm-up (${ctl_all_a:-?} and ${ctl_all_f:-?} in all)"
  echo "  heap calls in the output thread (the tick's dds_write): ${out_a:-?} allocations, ${out_f:-?} frees after the warm-up (${out_all_a:-?} and ${out_all_f:-?} in all)"
  echo "  the tick's outputs: ${outputs:-?}"
  echo "  serdata pools of the tick's topics: ${pools:-?}"
  echo "  server RSS: ${rss_warm} kB after the warm-up, ${rss_end} kB at the end (max ${rss_max} kB): growth ${growth} kB"
  echo "  device (kudaku-tool): ${fb_received} feedback received, ${fb_lost} ticks lost, max |F| ${force_max} N"
  echo "  recorder: ${mcap_bytes} bytes recorded; ${recorded}"
  echo "  subscriber (kudaku-snapshot): ${snapshots} pictures"
} | tee "$out/soak.txt"
if [ "$allocations_after" != "0" ] || [ "$frees_after" != "0" ]; then
  if [ "$heap" = strict ]; then
    echo "soak: FAILED: the tick made heap calls after the warm-up"; failed=1
  else
    echo "soak: the tick made heap calls after the warm-up (reported only: --heap report)"
  fi
fi
[ "${ticks:-0}" -gt 0 ] && [ "$fb_received" != "?" ] && [ $((fb_received * 10)) -ge $((ticks * 9)) ] ||
  { echo "soak: FAILED: the device received feedback for fewer than 90 % of the ticks"; failed=1; }
[ "$growth" -le "$max_growth_kb" ] || { echo "soak: FAILED: resident memory grew $growth kB after the warm-up (limit $max_growth_kb kB)"; failed=1; }
[ "$snapshots" -ge 1 ] || { echo "soak: FAILED: the subscriber drew nothing"; failed=1; }
[ "$keep" -eq 1 ] || rm -f "$out/soak.mcap"
exit "$failed"
