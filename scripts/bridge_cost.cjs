// The server's loop figures per phase of one run, from its kudaku/LoopStats recorded in an MCAP
// file (scripts/bridge_cost.sh). LoopStats holds histograms since the server started; the
// histogram of a phase is the difference of the last LoopStats before its end and the last one
// before its start. Reads the file with @mcap/core and decodes with Foxglove's OMG IDL decoder.
//   node bridge_cost.cjs FILE.mcap NAME:START_NS:END_NS ...
// Prints one line per phase and histogram: count, mean, p50, p90, p99, p99.9, max [us], and
// the mean of tick compute minus step compute (the DDS side of the tick).
"use strict";
const fs = require("fs");
const { McapIndexedReader } = require("@mcap/core");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");

function quantile(buckets, q) {
  const total = buckets.reduce((a, [, n]) => a + n, 0n);
  const need = BigInt(Math.ceil(Number(total) * q));
  let acc = 0n;
  for (const [upper, n] of buckets) {
    acc += n;
    if (acc >= need && n > 0n) return Number(upper) / 1000;
  }
  return NaN;
}

// Histogram b minus histogram a (both cumulative), as [[upper_ns, count]] and mean.
function difference(a, b) {
  const counts = new Map();
  b.bucket_upper_ns.forEach((u, i) => counts.set(u, b.bucket_count[i]));
  if (a) a.bucket_upper_ns.forEach((u, i) => counts.set(u, (counts.get(u) || 0n) - a.bucket_count[i]));
  const buckets = [...counts.entries()].filter(([, n]) => n > 0n).sort((x, y) => (x[0] < y[0] ? -1 : 1));
  const n = b.count - (a ? a.count : 0n);
  const sum = Number(b.mean_ns) * Number(b.count) - (a ? Number(a.mean_ns) * Number(a.count) : 0);
  return { buckets, count: n, mean_us: n > 0n ? sum / Number(n) / 1000 : NaN };
}

async function main() {
  const [file, ...phaseArgs] = process.argv.slice(2);
  const bytes = new Uint8Array(fs.readFileSync(file));
  const reader = await McapIndexedReader.Initialize({
    readable: { size: async () => BigInt(bytes.length),
                read: async (o, s) => bytes.subarray(Number(o), Number(o + s)) },
  });
  const stats = [];
  let decoder;
  for (const s of reader.schemasById.values())
    if (s.name === "kudaku::LoopStats") decoder = new MessageReader(s.name, parseIDL(new TextDecoder().decode(s.data)));
  for await (const m of reader.readMessages({ topics: ["kudaku/LoopStats"] }))
    stats.push([m.logTime, decoder.readMessage(m.data)]);
  const before = (t) => {
    let last = null;
    for (const [lt, v] of stats) if (lt <= t) last = v;
    return last;
  };
  const rows = [];
  for (const p of phaseArgs) {
    const [name, start, end] = p.split(":");
    const a = before(BigInt(start)), b = before(BigInt(end));
    if (!b) { console.log(`${name}: no LoopStats`); continue; }
    const means = {};
    for (const h of ["wake_lateness", "tick_compute", "step_compute"]) {
      const d = difference(a && a[h], b[h]);
      means[h] = d.mean_us;
      const f = (x) => (Number.isFinite(x) ? x.toFixed(1) : "-");
      const max = d.buckets.length ? Number(d.buckets[d.buckets.length - 1][0]) / 1000 : NaN;
      rows.push(`${name.padEnd(14)} ${h.padEnd(14)} ticks ${String(d.count).padStart(6)}  mean ${f(d.mean_us).padStart(6)}` +
                `  p50 ${f(quantile(d.buckets, 0.5)).padStart(6)}  p90 ${f(quantile(d.buckets, 0.9)).padStart(6)}` +
                `  p99 ${f(quantile(d.buckets, 0.99)).padStart(7)}  p99.9 ${f(quantile(d.buckets, 0.999)).padStart(7)}` +
                `  max<= ${f(max).padStart(7)}`);
    }
    const overruns = Number(b.overruns) - (a ? Number(a.overruns) : 0);
    // The tick's work besides World::step: taking commands, writing feedback, status and state
    // (where each DDS reader of a topic costs the server its send).
    rows.push(`${name.padEnd(14)} tick - step    mean ${(means.tick_compute - means.step_compute).toFixed(1).padStart(6)}` +
              `  overruns ${overruns}`);
  }
  console.log(rows.join("\n"));
}

main().catch((e) => { console.error(e.stack || String(e)); process.exit(1); });
