#!/usr/bin/env bash
# A long recorded session, then its verification (docs/recording.md, "Long sessions").
#
# 1. kudaku-server with config/scenes/poke.yaml and BodyState every tick (--state-every 1), a
#    kudaku-tool poking the block at 1 kHz for the whole session, and kudaku-record --reset
#    recording every topic (and the derived scene channels) for MINUTES minutes.
# 2. kudaku-sim --verify re-simulates the recording under /usr/bin/time -v.
# Reports the recorder's messages per second and drops (DDS sample-lost and sample-rejected, and
# the ticks missing from ToolInput and SimStatus),
# the file size per hour beside the uncompressed size (the chunks' records before
# compression), the verification's result, time, speed against real time and peak resident
# memory, and the recorder's own CPU and memory. Writes the same as JSON (long_session.json in
# the output directory). The recording is deleted at the end unless KEEP=1.
#
#   scripts/long_session.sh [MINUTES=60]
# Environment: KUDAKU_BUILD_DIR (default build/), KUDAKU_DOMAIN (default 183), OUT (output
# directory, default a new one under /tmp), KEEP=1 (keep the recording), RT=1 (as root: the
# server's tick thread SCHED_FIFO priority PRIORITY=80 pinned to CPU CPU=1 with mlockall, as
# scripts/loop_report.sh runs it), RECORD_ARGS (more kudaku-record options, e.g.
# "--compression lz4" or "--split-size 1G"), VERIFY_ARGS (more kudaku-sim --verify options),
# MAX_VERIFY_RSS_MIB (fail when the verification's peak resident memory is above it; the
# ctest LongSession.TwoMinutes sets 200). Exit status: kudaku-sim --verify's (0 match), or 1.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${KUDAKU_BUILD_DIR:-$root/build}
minutes=${1:-60}
domain=${KUDAKU_DOMAIN:-183}
out=${OUT:-$(mktemp -d /tmp/kudaku-long.XXXXXX)}
mkdir -p "$out"
cfg="$root/config/cyclonedds.xml"
seconds=$(awk -v m="$minutes" 'BEGIN { s = m * 60; if (s < 10) s = 10; printf "%d", s }')

server="$build/server/app/kudaku-server"
tool="$build/client_examples/tool/kudaku-tool"
record="$build/client_examples/recorder/kudaku-record"
sim="$build/server/app/kudaku-sim"
for b in "$server" "$tool" "$record" "$sim"; do
  [ -x "$b" ] || { echo "long_session: $b is missing; build first (scripts/setup.sh)" >&2; exit 1; }
done
[ -x /usr/bin/time ] || { echo "long_session: /usr/bin/time is missing (apt-get install time)" >&2; exit 1; }

rt_args=()
if [ "${RT:-0}" = 1 ]; then rt_args=(--priority "${PRIORITY:-80}" --cpu "${CPU:-1}" --mlock); fi
file="$out/session.mcap"
read -r -a record_extra <<< "${RECORD_ARGS:-}"
read -r -a verify_extra <<< "${VERIFY_ARGS:-}"

pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  if [ "${KEEP:-0}" != 1 ]; then rm -f "$out"/session*.mcap; fi
}
trap cleanup EXIT

echo "long_session: ${minutes} min (${seconds} s), domain $domain, output in $out"
echo "  load before: $(cut -d' ' -f1-3 /proc/loadavg)"
"$server" -c "$root/config/server.yaml" --scene "$root/config/scenes/poke.yaml" --state-every 1 \
  --domain "$domain" --dds-config "$cfg" --log-level warn "${rt_args[@]}" > "$out/server.txt" 2>&1 &
srv_pid=$!
pids+=("$srv_pid")
/usr/bin/time -v -o "$out/record.time" "$record" --reset --reset-wait 30 -q --duration "$seconds" \
  --domain "$domain" --dds-config "$cfg" -o "$file" "${record_extra[@]}" \
  > "$out/record.txt" 2> "$out/record.err" &
rec_pid=$!
pids+=("$rec_pid")
# The tool starts once the recorder has reset the scene, and pokes until the recording ends.
for _ in $(seq 1 600); do
  grep -q "server reset" "$out/record.err" 2>/dev/null && break
  kill -0 "$rec_pid" 2>/dev/null || break
  sleep 0.1
done
grep -q "server reset" "$out/record.err" || { echo "long_session: the recorder did not reset the server:" >&2; cat "$out/record.err" >&2; exit 1; }
"$tool" --tool-id 1 --wait-server 20 --duration "$((seconds + 5))" -q --domain "$domain" \
  --dds-config "$cfg" poke --start 0.0021 -0.0013 0.07 --target 0.0021 -0.0013 0.049 \
  --depth 0.005 --speed 0.02 --dwell 0.3 --pause 0.3 --repeat 1000000 > "$out/tool.txt" 2>&1 &
tool_pid=$!
pids+=("$tool_pid")
# Progress while recording: the file's size once a minute.
start=$(date +%s)
while kill -0 "$rec_pid" 2>/dev/null; do
  sleep 5
  now=$(date +%s)
  if [ $(( (now - start) % 60 )) -lt 5 ] && [ $((now - start)) -ge 60 ]; then
    size=$(du -cb "$out"/session*.mcap 2>/dev/null | tail -1 | cut -f1)
    echo "  recording: $(( (now - start) / 60 )) min, $(awk -v b="$size" 'BEGIN { printf "%.0f", b / 1048576 }') MiB, load $(cut -d' ' -f1 /proc/loadavg)"
  fi
done
rec_rc=0
wait "$rec_pid" || rec_rc=$?
kill -INT "$tool_pid" 2>/dev/null || true
wait "$tool_pid" 2>/dev/null || true
kill -INT "$srv_pid" 2>/dev/null || true
wait "$srv_pid" 2>/dev/null || true
pids=()
[ "$rec_rc" = 0 ] || { echo "long_session: kudaku-record failed ($rec_rc):" >&2; cat "$out/record.err" >&2; exit 1; }
echo "  load after recording: $(cut -d' ' -f1-3 /proc/loadavg)"

echo "long_session: verifying"
verify_rc=0
/usr/bin/time -v -o "$out/verify.time" "$sim" --verify "$file" -q --json "$out/verify.json" \
  "${verify_extra[@]}" > "$out/verify.txt" 2>&1 || verify_rc=$?

# The figures.
total_line=$(grep -m1 '^  total ' "$out/record.txt")
messages=$(echo "$total_line" | awk '{ print $2 }')
rate=$(echo "$total_line" | grep -oE '\([0-9.]+/s\)' | tr -d '()/s')
drops=$(echo "$total_line" | grep -oE 'drops [0-9]+' | awk '{ print $2 }')
rec_s=$(grep -m1 '^recorded ' "$out/record.txt" | awk '{ print $2 }')
file_bytes=$(du -cb "$out"/session*.mcap | tail -1 | cut -f1)
files=$(ls "$out"/session*.mcap | wc -l)
chunk_line=$(grep -m1 '^chunks: ' "$out/record.txt" || true)
to_bytes() { awk -v v="$1" -v u="$2" 'BEGIN { m = 1; if (u == "KiB") m = 1024; if (u == "MiB") m = 1048576;
  if (u == "GiB") m = 1073741824; printf "%.0f", v * m }'; }
uncompressed=$(to_bytes "$(echo "$chunk_line" | awk '{ print $2 }')" "$(echo "$chunk_line" | awk '{ print $3 }')")
rec_cpu=$(grep 'Percent of CPU' "$out/record.time" | grep -oE '[0-9]+%')
rec_rss=$(grep 'Maximum resident' "$out/record.time" | grep -oE '[0-9]+$')
v_wall=$(grep 'Elapsed (wall clock)' "$out/verify.time" | awk '{ print $NF }')
v_s=$(echo "$v_wall" | awk -F: '{ if (NF == 3) print $1 * 3600 + $2 * 60 + $3; else print $1 * 60 + $2 }')
v_rss=$(grep 'Maximum resident' "$out/verify.time" | grep -oE '[0-9]+$')
# (the JSON's keys are sorted: the top-level "result" and "ticks_compared" come after the
# generations' own)
result=$(grep -oE '"result": *"[a-z]+"' "$out/verify.json" | tail -1 | grep -oE '[a-z]+"$' | tr -d '"' || true)
compared=$(grep -oE '"ticks_compared": *[0-9]+' "$out/verify.json" | tail -1 | grep -oE '[0-9]+$' || true)
missing=$(grep -oE '"statuses_missing": *[0-9]+' "$out/verify.json" | awk -F: '{ s += $2 } END { print s + 0 }')
per_hour() { awk -v b="$1" -v s="$rec_s" 'BEGIN { printf "%.2f", b / s * 3600 / 1073741824 }'; }

echo
echo "session: ${rec_s} s recorded into $files file(s), server SCHED_FIFO: ${RT:-0}"
echo "  messages: $messages, $rate/s; drops (DDS lost + rejected + tick gaps): $drops"
echo "  file: $(awk -v b="$file_bytes" 'BEGIN { printf "%.1f", b / 1048576 }') MiB, $(per_hour "$file_bytes") GiB per hour; uncompressed (chunk records): $(per_hour "$uncompressed") GiB per hour ($(awk -v u="$uncompressed" -v b="$file_bytes" 'BEGIN { printf "%.2f", u / b }')x)"
echo "  recorder: ${rec_cpu} of a CPU, peak RSS $((rec_rss / 1024)) MiB"
echo "  verify: $result (exit $verify_rc), $compared ticks compared, $missing without a recorded status; ${v_s} s, $(awk -v r="$rec_s" -v v="$v_s" 'BEGIN { printf "%.1f", r / v }')x real time; peak RSS $((v_rss / 1024)) MiB"
echo "  server: $(grep -E '^kudaku-server:' "$out/server.txt" | head -1)"
grep -E '^  (step compute|overruns)' "$out/server.txt" | head -2 | sed 's/^ */          /'
echo "  load at the end: $(cut -d' ' -f1-3 /proc/loadavg)"

cat > "$out/long_session.json" <<EOF
{"minutes": $minutes, "recorded_s": $rec_s, "files": $files, "messages": $messages,
 "messages_per_s": $rate, "drops": $drops, "file_bytes": $file_bytes,
 "uncompressed_bytes": $uncompressed,
 "file_gib_per_hour": $(per_hour "$file_bytes"), "uncompressed_gib_per_hour": $(per_hour "$uncompressed"),
 "recorder_peak_rss_kib": $rec_rss, "verify_result": "$result", "verify_exit": $verify_rc,
 "ticks_compared": ${compared:-0}, "verify_s": $v_s, "verify_peak_rss_kib": $v_rss,
 "realtime_factor": $(awk -v r="$rec_s" -v v="$v_s" 'BEGIN { printf "%.2f", r / v }'), "rt": ${RT:-0}}
EOF
echo "long_session: $out/long_session.json"
if [ -n "${MAX_VERIFY_RSS_MIB:-}" ] && [ "$((v_rss / 1024))" -gt "$MAX_VERIFY_RSS_MIB" ]; then
  echo "long_session: the verification's peak RSS $((v_rss / 1024)) MiB is above $MAX_VERIFY_RSS_MIB MiB" >&2
  exit 1
fi
exit "$verify_rc"
