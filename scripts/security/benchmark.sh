#!/usr/bin/env bash
# The cost of DDS Security (docs/safety.md, "The cost of security"): the same server and the same
# 1 kHz latency client twice, over config/cyclonedds.xml and over config/cyclonedds-secure.xml,
# side by side: pose-to-force latency (kudaku-latency, locked to the server's ticks, so the figures
# do not depend on the client's phase) and the tick thread's heap
# calls (kudaku-server-probed).
#
#   bash scripts/security/benchmark.sh [SECONDS] [--out DIR]      # default 20 s a run, build/bench-security
#
# On a shared machine take the lock and give the server a core: the script runs the server with
# `chrt -f 80 taskset -c 1` when it may (root), e.g.
#   flock /work/wt/measure.lock bash scripts/security/benchmark.sh 20
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${KUDAKU_BUILD_DIR:-$root/build}
seconds=${1:-20}
[ $# -gt 0 ] && shift
out="$build/bench-security"
[ "${1:-}" = "--out" ] && out=$2
domain=${KUDAKU_DOMAIN:-0}
mkdir -p "$out"
export KUDAKU_SECURITY_DIR=${KUDAKU_SECURITY_DIR:-$build/security}
[ -f "$KUDAKU_SECURITY_DIR/governance.p7s" ] || bash "$root/scripts/security/make-identities.sh" "$KUDAKU_SECURITY_DIR" >/dev/null
auth=$(dpkg -L libddsc0debian 2>/dev/null | grep '/libdds_security_auth.so$' | head -n1 || true)
[ -n "$auth" ] && export KUDAKU_DDS_SECURITY_LIBS=${KUDAKU_DDS_SECURITY_LIBS:-$(dirname "$auth")}
rt=()
[ "$(id -u)" -eq 0 ] && rt=(chrt -f 80 taskset -c 1)

run() {  # name config
  local name=$1 xml=$2
  env KUDAKU_IDENTITY=server "${rt[@]}" "$build/tests/soak/kudaku-server-probed" --config "$root/config/server.yaml" \
    --domain "$domain" --dds-config "$xml" --log-level warn > "$out/$name-server.log" 2>&1 &
  local server=$!
  env KUDAKU_IDENTITY=device "$build/client_examples/latency/kudaku-latency" --domain "$domain" --dds-config "$xml" \
    --mode locked --duration "$seconds" --warmup 3 --wait-server 30 --json "$out/$name.json" -q \
    > "$out/$name-latency.log" 2>&1 || true
  kill -TERM "$server"
  wait "$server" || true
  python3 - "$name" "$out/$name.json" "$out/$name-server.log" <<'PY'
import json, re, sys
name, js, log = sys.argv[1:]
j = json.load(open(js))
l = j["latency_us"]
s = open(log).read()
h = re.search(r"heap calls in the ticks: (\d+) allocations, (\d+) frees", s)
t = re.search(r"kudaku-server: (\d+) ticks", s)
print(f"{name:8s} latency p50 {l['p50']:7.0f} us  p90 {l['p90']:7.0f} us  p99 {l['p99']:7.0f} us  max {l['max']:7.0f} us"
      f"  ({l['count']} samples; one-way p50 {j['one_way_us']['p50']:.0f} us)"
      f"  tick heap calls {h.group(1) if h else '?'} alloc / {h.group(2) if h else '?'} free in {t.group(1) if t else '?'} ticks")
PY
}
{
  echo "DDS Security benchmark: $seconds s a run, domain $domain, server ${rt[*]:-SCHED_OTHER}, load $(cut -d' ' -f1-3 /proc/loadavg)"
  run plain "$root/config/cyclonedds.xml"
  run secure "$root/config/cyclonedds-secure.xml"
} | tee "$out/benchmark.txt"
