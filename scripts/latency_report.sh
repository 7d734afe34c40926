#!/usr/bin/env bash
# Pose-to-force latency and the server's wake-up lateness against their floors, in one run
# (docs/latency.md, "The report"). Run as root: cyclictest, the server and kudaku-latency use
# SCHED_FIFO and mlock.
#
#   scripts/latency_report.sh [SECONDS=30] [PRIORITY]          (as root)
#
# 1. cyclictest alone: SCHED_FIFO PRIORITY, the server's period, CPU 0, SECONDS long: the
#    machine's wake-up floor.
# 2. ddsperf ping-pong on loopback (config/cyclonedds.xml, payload 96 bytes like ToolFeedback,
#    1 kHz, DDSPERF_SECONDS long): the DDS round-trip floor.
# 3. For --mode free, then --mode locked: kudaku-server (PRIORITY, CPU 1, mlock, the poke scene)
#    with kudaku-latency (SCHED_FIFO PRIORITY-10, any CPU) for SECONDS after a 1 s warm-up, and
#    cyclictest beside them on CPU 0 at PRIORITY, as scripts/loop_report.sh runs it, so the
#    server's lateness is compared with cyclictest's under the same load, in the same minute.
# Prints the figures side by side and as ratios: the server's wake-up lateness (its SimStatus
# stream) against cyclictest's, and pose-to-force latency against the ddsperf round trip plus
# one step compute (p50 of SimStatus.step_compute_ns). Writes summary.json, the runs' JSON and
# the PNGs (latency_free_histogram.png, ...) to OUT (default build/latency-report).
#
# PRIORITY: rt.priority of config/server.yaml, or 80 (scripts/loop_report.sh's) when that is 0;
# the period is the file's `period`. Environment: KUDAKU_BUILD_DIR (default build),
# KUDAKU_LATENCY_OUT (output dir), KUDAKU_DOMAIN (default 39), DDSPERF_SECONDS (default 15).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${KUDAKU_BUILD_DIR:-$root/build}
out=${KUDAKU_LATENCY_OUT:-$root/build/latency-report}
seconds=${1:-30}
domain=${KUDAKU_DOMAIN:-39}
ddsperf_s=${DDSPERF_SECONDS:-15}
yaml="$root/config/server.yaml"
export CYCLONEDDS_URI="file://$root/config/cyclonedds.xml"

# The server's priority and period from its configuration (plain "key: value" lines).
cfg_prio=$(awk '/^rt:/ { rt = 1; next } /^[^ #]/ { rt = 0 } rt && $1 == "priority:" { print $2; exit }' "$yaml")
cfg_period=$(awk '$1 == "period:" { print $2; exit }' "$yaml")
prio=${2:-${cfg_prio:-0}}
[ "$prio" -gt 0 ] 2>/dev/null || prio=80
period_us=$(awk -v p="${cfg_period:-0.001}" 'BEGIN { printf "%d", p * 1e6 + 0.5 }')
client_prio=$((prio > 10 ? prio - 10 : 1))

server="$build/server/app/kudaku-server"
latency="$build/client_examples/latency/kudaku-latency"
for b in "$server" "$latency"; do
  [ -x "$b" ] || { echo "latency_report: $b is missing; build first" >&2; exit 1; }
done
for t in cyclictest ddsperf python3; do
  command -v "$t" >/dev/null || { echo "latency_report: $t is missing (scripts/packages.txt)" >&2; exit 1; }
done
[ "$(id -u)" -eq 0 ] || { echo "latency_report: run as root (SCHED_FIFO, mlock)" >&2; exit 1; }
mkdir -p "$out"
echo "latency_report: SCHED_FIFO $prio (kudaku-latency $client_prio), period $period_us us," \
     "$seconds s per phase, domain $domain; output in $out"

loops=$((seconds * 1000000 / period_us))
echo "1/4 cyclictest alone, $seconds s"
cyclictest -p "$prio" -i "$period_us" -m -l "$loops" -q -h 20000 -a 0 -t 1 > "$out/cyclictest_alone.txt" 2>&1

echo "2/4 ddsperf ping-pong, 96 bytes at 1 kHz, $ddsperf_s s"
ddsperf -i "$domain" -D $((ddsperf_s + 4)) -T KS pong > "$out/ddsperf_pong.txt" 2>&1 &
pong=$!
sleep 1
ddsperf -i "$domain" -D "$ddsperf_s" -T KS ping 1kHz size 96 > "$out/ddsperf_ping.txt" 2>&1 || true
kill "$pong" 2>/dev/null || true
wait "$pong" 2>/dev/null || true

phase=3
for mode in free locked; do
  echo "$phase/4 kudaku-server + kudaku-latency --mode $mode, $seconds s, cyclictest beside"
  phase=$((phase + 1))
  beside=$((seconds + 6))
  cyclictest -p "$prio" -i "$period_us" -m -D "${beside}s" -q -h 20000 -a 0 -t 1 \
    > "$out/cyclictest_$mode.txt" 2>&1 &
  ct=$!
  "$server" --priority "$prio" --cpu 1 --mlock --domain "$domain" --log-level warn \
    > "$out/server_$mode.txt" 2>&1 &
  srv=$!
  "$latency" --domain "$domain" --mode "$mode" --duration "$seconds" --warmup 1 \
    --priority "$client_prio" --json "$out/latency_$mode.json" --png-prefix "$out/latency_$mode" \
    > "$out/latency_$mode.txt" 2>&1 || echo "  kudaku-latency failed: see $out/latency_$mode.txt"
  kill -TERM "$srv" 2>/dev/null || true
  wait "$srv" || true
  wait "$ct" || true
done

python3 - "$out" "$prio" "$client_prio" "$period_us" "$seconds" "$ddsperf_s" <<'PY'
import json, os, re, sys
out, prio, cprio, period_us, seconds, ddsperf_s = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]), int(sys.argv[6])

def cyclictest(path):
    """Percentiles [us] from cyclictest's histogram (one thread): the nearest-rank rule."""
    hist, mx = {}, None
    for line in open(path):
        m = re.match(r"^(\d+)\s+(\d+)\s*$", line)
        if m:
            hist[int(m.group(1))] = int(m.group(2))
        m = re.search(r"Max Latencies:\s*(\d+)", line)
        if m:
            mx = int(m.group(1))
    total = sum(hist.values())
    if total == 0:
        return None
    def pct(q):
        need, acc = q * total, 0
        for us in sorted(hist):
            acc += hist[us]
            if acc >= need:
                return us
    return {"samples": total, "p50": pct(0.5), "p90": pct(0.9), "p99": pct(0.99), "p99_9": pct(0.999), "max": mx}

def ddsperf(path):
    """ddsperf prints round-trip percentiles per 1 s window: the median over the windows of each."""
    rows = []
    for line in open(path):
        m = re.search(r"size (\d+) mean ([\d.]+)us min ([\d.]+)us 50% ([\d.]+)us 90% ([\d.]+)us 99% ([\d.]+)us max ([\d.]+)us cnt (\d+)", line)
        if m:
            rows.append([float(x) for x in m.groups()])
    rows = rows[1:] if len(rows) > 2 else rows  # the first window includes discovery
    if not rows:
        return None
    med = lambda xs: sorted(xs)[len(xs) // 2]
    return {"windows": len(rows), "size_bytes": int(rows[0][0]), "roundtrips": int(sum(r[7] for r in rows)),
            "min": min(r[2] for r in rows), "p50": med([r[3] for r in rows]), "p90": med([r[4] for r in rows]),
            "p99": med([r[5] for r in rows]), "max": max(r[6] for r in rows)}

def load(path):
    try:
        return json.load(open(path))
    except (OSError, ValueError):
        return None

s = {"priority": prio, "client_priority": cprio, "period_us": period_us, "seconds": seconds,
     "cyclictest_alone": cyclictest(os.path.join(out, "cyclictest_alone.txt")),
     "ddsperf_roundtrip_us": ddsperf(os.path.join(out, "ddsperf_ping.txt"))}
for mode in ("free", "locked"):
    s[mode] = {"cyclictest_beside": cyclictest(os.path.join(out, f"cyclictest_{mode}.txt")),
               "latency": load(os.path.join(out, f"latency_{mode}.json"))}

def f(x):
    return "-" if x is None else f"{x:8.1f}"
print()
print(f"wake-up lateness [us]                 {'p50':>8} {'p90':>8} {'p99':>8} {'p99.9':>8} {'max':>8}")
ca = s["cyclictest_alone"]
if ca:
    print(f"  cyclictest alone (CPU 0)            {f(ca['p50'])} {f(ca['p90'])} {f(ca['p99'])} {f(ca['p99_9'])} {f(ca['max'])}")
for mode in ("free", "locked"):
    ct, lat = s[mode]["cyclictest_beside"], s[mode]["latency"]
    if ct:
        print(f"  cyclictest beside, {mode:6} phase     {f(ct['p50'])} {f(ct['p90'])} {f(ct['p99'])} {f(ct['p99_9'])} {f(ct['max'])}")
    if lat:
        w = lat["server"]["wake_lateness_us"]
        print(f"  kudaku-server (SimStatus), {mode:6}  {f(w['p50'])} {f(w['p90'])} {f(w['p99'])} {f(w['p99_9'])} {f(w['max'])}")
    if ct and lat:
        w = lat["server"]["wake_lateness_us"]
        d99 = w["p99"] - ct["p99"]
        s[mode]["server_vs_cyclictest"] = {"p50_ratio": w["p50"] / ct["p50"] if ct["p50"] else None,
                                           "p99_ratio": w["p99"] / ct["p99"] if ct["p99"] else None,
                                           "p99_difference_us": d99, "aim_within_50us": d99 <= 50}
        r = s[mode]["server_vs_cyclictest"]
        print(f"    server / cyclictest: p50 x{r['p50_ratio']:.2f}, p99 x{r['p99_ratio']:.2f};"
              f" p99 difference {d99:+.1f} us (aim: <= 50 us): {'met' if d99 <= 50 else 'not met'}")

dp = s["ddsperf_roundtrip_us"]
print()
if dp:
    print(f"ddsperf round trip, {dp['size_bytes']} B, 1 kHz [us]: min {dp['min']:.1f}, p50 {dp['p50']:.1f}, p90 {dp['p90']:.1f},"
          f" p99 {dp['p99']:.1f}, max {dp['max']:.1f} (median of {dp['windows']} 1-s windows)")
print(f"pose-to-force latency [us]            {'p50':>8} {'p90':>8} {'p99':>8} {'p99.9':>8} {'max':>8}   floor  p50/floor")
for mode in ("free", "locked"):
    lat = s[mode]["latency"]
    if not lat:
        print(f"  {mode}: no result")
        continue
    L = lat["latency_us"]
    step50 = lat["server"]["step_compute_us"]["p50"]
    floor = dp["p50"] + step50 if dp else None
    s[mode]["floor_us"] = floor
    s[mode]["latency_over_floor"] = L["p50"] / floor if floor else None
    extra = f"  {floor:6.1f}   x{L['p50'] / floor:.2f}" if floor else ""
    print(f"  {mode:6} {'(lead ' + format(lat['lead_us'], '.0f') + ' us)' if lat.get('lead_us') else '':16}"
          f"      {f(L['p50'])} {f(L['p90'])} {f(L['p99'])} {f(L['p99_9'])} {f(L['max'])}{extra}")
    print(f"         wait for the tick p50 {lat['wait_us']['p50']:.1f}, tick + return p50 {lat['service_us']['p50']:.1f},"
          f" step p50 {step50:.1f}; feedback lost {lat['feedback']['lost']}, late {lat['feedback']['late']},"
          f" superseded {lat['commands']['superseded']}, deadline missed {lat['deadline_missed']['feedback_reader']},"
          f" overruns {lat['server']['overruns']}")
if s["locked"]["latency"]:
    p50 = s["locked"]["latency"]["latency_us"]["p50"]
    s["aim_locked_p50_le_300us"] = p50 <= 300
    print(f"  aim: locked p50 <= 300 us: {p50:.1f} us, {'met' if p50 <= 300 else 'not met'}")
if dp:
    print(f"  floor = ddsperf round-trip p50 + step compute p50 (from the same phase's SimStatus)")
json.dump(s, open(os.path.join(out, "summary.json"), "w"), indent=2)
print(f"\nsummary: {os.path.join(out, 'summary.json')}")
PY
