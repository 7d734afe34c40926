// Decodes every message of a kudaku recording with the MCAP tools' own libraries, none of them
// kudaku's code: @mcap/core reads the file (through its index), @foxglove/omgidl-parser parses
// each Schema's OMG IDL text and @foxglove/omgidl-serialization decodes the CDR messages (what
// Foxglove does when it opens the file). Then checks what a live session must hold:
//   node decode_mcap.cjs FILE.mcap SCENE.yaml
// Prints a JSON report (per-topic counts and the checked facts); exits 1 on the first failure.
"use strict";
const fs = require("fs");
const { McapIndexedReader } = require("@mcap/core");
// The MCAP tools' own chunk decompression (zstd, lz4, bz2 as WebAssembly builds).
const { loadDecompressHandlers } = require("@mcap/support");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");

function fail(msg) {
  console.error("decode_mcap: " + msg);
  process.exit(1);
}

async function main() {
  const [file, scenePath] = process.argv.slice(2);
  const bytes = new Uint8Array(fs.readFileSync(file));
  const reader = await McapIndexedReader.Initialize({
    decompressHandlers: await loadDecompressHandlers(),
    readable: {
      size: async () => BigInt(bytes.length),
      read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
    },
  });
  const decoders = new Map();
  for (const s of reader.schemasById.values())
    decoders.set(s.id, new MessageReader(s.name, parseIDL(new TextDecoder().decode(s.data))));

  const counts = {};
  const byTopic = {};
  const keep = (topic) => !["kudaku/BodyState"].includes(topic);  // keep memory small
  let bodyStates = 0, bodyStatesChecked = 0;
  const topology = new Map();  // body_id -> {mass_count, springs}
  const pendingStates = [];
  for await (const m of reader.readMessages()) {
    const ch = reader.channelsById.get(m.channelId);
    let v;
    try {
      v = decoders.get(ch.schemaId).readMessage(m.data);
    } catch (e) {
      fail(`${ch.topic}: message ${m.sequence} does not decode: ${e.message}`);
    }
    counts[ch.topic] = (counts[ch.topic] || 0) + 1;
    if (ch.topic === "kudaku/BodyTopology")
      topology.set(v.body_id, { mass_count: v.mass_count, springs: v.springs.length,
                                rest: v.rest_lengths.length, generation: v.generation });
    if (ch.topic === "kudaku/BodyState") {
      ++bodyStates;
      pendingStates.push({ body_id: v.body_id, generation: v.generation,
                           positions: v.positions.length, springs: v.spring_state.length,
                           finite: v.positions.every((p) => Number.isFinite(p.x) &&
                                                         Number.isFinite(p.y) &&
                                                         Number.isFinite(p.z)) });
    }
    if (keep(ch.topic)) (byTopic[ch.topic] = byTopic[ch.topic] || []).push(v);
  }
  // BodyState against the topology of its body and generation.
  for (const s of pendingStates) {
    const t = topology.get(s.body_id);
    if (!t || t.generation !== s.generation) continue;
    if (s.positions !== t.mass_count) fail(`BodyState ${s.body_id}: ${s.positions} positions, topology ${t.mass_count}`);
    if (s.springs !== t.springs) fail(`BodyState ${s.body_id}: ${s.springs} spring states, topology ${t.springs}`);
    if (!s.finite) fail(`BodyState ${s.body_id}: non-finite position`);
    ++bodyStatesChecked;
  }
  for (const [id, t] of topology)
    if (t.springs !== t.rest) fail(`BodyTopology ${id}: ${t.springs} springs, ${t.rest} rest lengths`);
  if (bodyStates === 0 || bodyStatesChecked === 0) fail("no BodyState checked against its topology");

  // BodySurface (docs/protocol.md): every body has a full surface (a late recorder's history may
  // start with changes before it), and every triangle names masses of its body's topology.
  const surfaces = byTopic["kudaku/BodySurface"] || [];
  const surfaceBodies = new Set();
  for (const s of surfaces) {
    if (s.full) surfaceBodies.add(s.body_id);
    const t = topology.get(s.body_id);
    if (!t || t.generation !== s.generation) continue;
    for (const tri of s.added)
      if (tri.a >= t.mass_count || tri.b >= t.mass_count || tri.c >= t.mass_count)
        fail(`BodySurface ${s.body_id}: triangle of face ${tri.face} names a mass beyond ${t.mass_count}`);
  }
  for (const id of topology.keys()) if (!surfaceBodies.has(id)) fail(`no full BodySurface of body ${id}`);

  // SimStatus: ticks strictly increase within a generation (no duplicates, no reordering).
  const status = byTopic["kudaku/SimStatus"] || [];
  if (status.length === 0) fail("no SimStatus");
  let lost = 0;
  for (let i = 1; i < status.length; ++i) {
    const a = status[i - 1], b = status[i];
    if (a.generation !== b.generation || b.run_state !== 1 /* RUNNING */ || a.run_state !== 1) continue;
    if (b.tick <= a.tick) fail(`SimStatus ticks not increasing: ${a.tick} then ${b.tick}`);
    lost += Number(b.tick - a.tick) - 1;
  }
  // ToolFeedback echoes ToolCommand seqs that the tool sent.
  const sent = new Set((byTopic["kudaku/ToolCommand"] || []).map((c) => c.seq));
  const fb = byTopic["kudaku/ToolFeedback"] || [];
  let echoed = 0, touching = 0;
  for (const f of fb) {
    if (f.applied_seq !== 0n && sent.has(f.applied_seq)) ++echoed;
    if (f.contact_count > 0) ++touching;
  }
  if (echoed === 0) fail("no ToolFeedback echoes a recorded ToolCommand seq");
  // SceneInfo holds the scene file's text.
  const scenes = byTopic["kudaku/SceneInfo"] || [];
  if (scenes.length === 0) fail("no SceneInfo");
  const sceneText = fs.readFileSync(scenePath, "utf8");
  if (scenes[0].scene_yaml !== sceneText) fail("SceneInfo.scene_yaml is not the scene file's text");
  // LoopStats: the buckets add up to the count (both read while the loop records, so they may
  // differ by the few ticks between the two reads).
  const ls = byTopic["kudaku/LoopStats"] || [];
  if (ls.length === 0) fail("no LoopStats");
  const h = ls[ls.length - 1].wake_lateness;
  const sum = h.bucket_count.reduce((a, b) => a + b, 0n);
  if (h.bucket_count.length !== h.bucket_upper_ns.length) fail("LoopStats bucket sequences differ in length");
  const diff = sum > h.count ? sum - h.count : h.count - sum;
  if (h.count === 0n || diff > 10n) fail(`LoopStats wake_lateness: buckets sum to ${sum}, count ${h.count}`);

  console.log(JSON.stringify({
    counts, bodyStatesChecked, statusLostTicks: lost, feedbackEchoingCommands: echoed,
    feedbackTouching: touching, sceneInfo: scenes.length, surfaceBodies: surfaceBodies.size,
  }));
}

main().catch((e) => fail(e.stack || String(e)));
