// Checks the derived scene channels of a kudaku recording (docs/foxglove.md) with Foxglove's
// own libraries and definitions, none of them kudaku's code:
//   node check_foxglove.cjs FILE.mcap RATE_HZ FORCE_SCALE_M_PER_N
//
// 1. Definitions. @foxglove/schemas (the package Foxglove publishes its well-known schemas in)
//    generates the OMG IDL of SceneUpdate, FrameTransform and every type they use; kudaku's
//    schema text, as stored in the file, must define exactly those types, member by member
//    (name, type, sequence or array, enum, default), both parsed by @foxglove/omgidl-parser.
// 2. Messages. Every message of foxglove/bodies, foxglove/tools and foxglove/tf decodes with
//    @foxglove/omgidl-serialization against the package's definitions, and gives the same
//    value as against kudaku's schema text.
// 3. Content against the native topics of the same file: a body entity drawn solid holds the
//    triangles of the kudaku/BodySurface revision it names (assembled here from the recorded
//    full samples and changes), each at its BodyState's positions, the crack faces in their own
//    list; a body entity drawn as its wire frame has its BodyState's positions as spheres and
//    the elastic and the yielded springs of BodyTopology with that state as its two lines
//    (broken ones absent); bodies are thinned to RATE_HZ of simulated time
//    (exactly one derived state per frame the native BodyStates cover); each tool arrow is
//    that tick's ToolFeedback force times FORCE_SCALE (none before the tool's first position); each FrameTransform the pose of a
//    ToolInput with the same source timestamp.
// Prints a JSON report; exits 1 on the first failure.
"use strict";
const fs = require("fs");
const { McapIndexedReader } = require("@mcap/core");
// The MCAP tools' own chunk decompression (zstd, lz4, bz2 as WebAssembly builds).
const { loadDecompressHandlers } = require("@mcap/support");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");
const { packageDefinitions, compareDefinitions, same } =
  require(require("path").join(__dirname, "../support/foxglove_definitions.cjs"));

function fail(msg) {
  console.error("check_foxglove: " + msg);
  process.exit(1);
}

const meta = (e, key) => (e.metadata.find((kv) => kv.key === key) || {}).value;

async function main() {
  const [file, rateArg, scaleArg] = process.argv.slice(2);
  const rate = Number(rateArg), forceScale = Number(scaleArg);
  const bytes = new Uint8Array(fs.readFileSync(file));
  const reader = await McapIndexedReader.Initialize({
    decompressHandlers: await loadDecompressHandlers(),
    readable: {
      size: async () => BigInt(bytes.length),
      read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
    },
  });

  // 1. Definitions.
  const theirs = packageDefinitions(["SceneUpdate", "FrameTransform"]);
  const kudakuReaders = new Map(), packageReaders = new Map();
  let compared = null;
  for (const s of reader.schemasById.values()) {
    if (!s.name.startsWith("foxglove::")) continue;
    if (s.encoding !== "omgidl") fail(`schema ${s.name}: encoding ${s.encoding}`);
    const ours = parseIDL(new TextDecoder().decode(s.data));
    compared = compareDefinitions(ours, theirs, fail);
    kudakuReaders.set(s.id, new MessageReader(s.name, ours));
    packageReaders.set(s.id, new MessageReader(s.name, theirs));
  }
  const expectSchema = { "foxglove/bodies": "foxglove::SceneUpdate",
                         "foxglove/tools": "foxglove::SceneUpdate",
                         "foxglove/tf": "foxglove::FrameTransform" };
  const channelOf = {};
  for (const ch of reader.channelsById.values()) {
    if (!(ch.topic in expectSchema)) continue;
    const schema = reader.schemasById.get(ch.schemaId);
    if (!schema || schema.name !== expectSchema[ch.topic]) fail(`${ch.topic}: schema ${schema && schema.name}`);
    if (ch.messageEncoding !== "cdr") fail(`${ch.topic}: message encoding ${ch.messageEncoding}`);
    channelOf[ch.id] = ch.topic;
  }
  if (Object.keys(channelOf).length !== 3) fail(`derived channels: ${Object.values(channelOf)}`);

  // 2. Every derived message with both definitions; keep what the content checks need.
  const counts = {};
  const bodies = new Map();   // "body/tick" -> entity
  const bodyTicks = new Map(); // body -> [tick]
  const arrows = [];           // [tick, tool_id, entity]
  const transforms = [];       // [publishTime, FrameTransform]
  let deletions = 0;
  // Per body or tool: when its position first appeared (a body entity or a transform); before
  // that a tool's force has no place for its arrow.
  const firstPosition = new Map();
  for await (const m of reader.readMessages({ topics: Object.keys(expectSchema) })) {
    const topic = channelOf[m.channelId];
    let ours, pkg;
    try {
      pkg = packageReaders.get(reader.channelsById.get(m.channelId).schemaId).readMessage(m.data);
    } catch (e) {
      fail(`${topic} message ${m.sequence} does not decode with @foxglove/schemas' definitions: ${e.message}`);
    }
    ours = kudakuReaders.get(reader.channelsById.get(m.channelId).schemaId).readMessage(m.data);
    if (!same(ours, pkg)) fail(`${topic} message ${m.sequence}: kudaku's schema and the package's decode differently`);
    counts[topic] = (counts[topic] || 0) + 1;
    const stampNs = (t) => BigInt(t.sec) * 1000000000n + BigInt(t.nsec);
    if (topic === "foxglove/tf") {
      if (stampNs(pkg.timestamp) !== m.publishTime) fail(`foxglove/tf ${m.sequence}: timestamp is not the publish time`);
      transforms.push([m.publishTime, pkg]);
      const tool = Number(pkg.child_frame_id.replace(/^tool_/, ""));
      if (!firstPosition.has(tool)) firstPosition.set(tool, m.logTime);
      continue;
    }
    deletions += pkg.deletions.length;
    for (const e of pkg.entities) {
      if (e.frame_id !== "world") fail(`${topic}: entity ${e.id} in frame ${e.frame_id}`);
      if (stampNs(e.timestamp) !== m.publishTime) fail(`${topic} ${e.id}: timestamp is not the publish time`);
      if (topic === "foxglove/bodies") {
        const body = Number(meta(e, "body_id")), tick = BigInt(meta(e, "tick"));
        if (e.id !== `body_${body}`) fail(`body entity id ${e.id} for body ${body}`);
        bodies.set(`${body}/${tick}/${meta(e, "generation")}`, e);
        if (!firstPosition.has(body)) firstPosition.set(body, m.logTime);
        if (!bodyTicks.has(body)) bodyTicks.set(body, []);
        bodyTicks.get(body).push(tick);
      } else {
        arrows.push([BigInt(meta(e, "tick")), Number(meta(e, "tool_id")), e, m.logTime]);
      }
    }
  }
  if (!counts["foxglove/bodies"]) fail("no foxglove/bodies message");

  // 3. Content against the native messages.
  // The surfaces first: every revision of each body's surface, assembled from the recorded
  // BodySurface samples in order (docs/protocol.md, "BodySurface"), as a set of "a,b,c,kind".
  const surfaceReader = (() => {
    for (const s of reader.schemasById.values())
      if (s.name === "kudaku::BodySurface") return new MessageReader(s.name, parseIDL(new TextDecoder().decode(s.data)));
    return null;
  })();
  const surfaceAt = new Map(); // "body/generation/revision" -> Set("a,b,c,kind")
  const heldSurface = new Map(); // "body/generation" -> { revision, faces: Map(face -> tri) }
  let surfaceSamples = 0;
  if (surfaceReader) {
    for await (const m of reader.readMessages({ topics: ["kudaku/BodySurface"] })) {
      const v = surfaceReader.readMessage(m.data);
      ++surfaceSamples;
      const key = `${v.body_id}/${v.generation}`;
      let held = heldSurface.get(key);
      if (v.full) {
        held = { revision: v.revision, faces: new Map() };
        for (const t of v.added) held.faces.set(t.face, t);
      } else {
        if (!held || held.revision !== v.base_revision) { heldSurface.delete(key); continue; }
        for (const f of v.removed) if (!held.faces.delete(f)) fail(`BodySurface ${key} revision ${v.revision}: removes face ${f}, not there`);
        for (const t of v.added) held.faces.set(t.face, t);
        held.revision = v.revision;
      }
      if (held.faces.size !== v.triangle_count) fail(`BodySurface ${key} revision ${v.revision}: ${held.faces.size} triangles, triangle_count ${v.triangle_count}`);
      heldSurface.set(key, held);
      surfaceAt.set(`${key}/${v.revision}`, new Set([...held.faces.values()].map((t) => `${t.a},${t.b},${t.c},${t.kind}`)));
    }
  }
  let solidsCompared = 0, trianglesCompared = 0, wireCompared = 0, solidLost = 0;
  const solidSince = new Set(); // "body/generation" drawn solid at least once
  const native = {};
  for (const s of reader.schemasById.values())
    if (s.name.startsWith("kudaku::")) native[s.name] = new MessageReader(s.name, parseIDL(new TextDecoder().decode(s.data)));
  const topology = new Map(); // "body/generation" -> topology
  let dt = 0.001;
  const nativeTicks = new Map(); // body -> [tick] of every native BodyState after the first derived
  const feedback = new Map();    // "tool/tick" -> ToolFeedback
  const inputs = new Map();      // publishTime -> ToolInput
  let statesCompared = 0, springsCompared = 0;
  const counted = { elastic: 0, yielded: 0, broken: 0 };
  for await (const m of reader.readMessages({ topics: ["kudaku/BodyTopology", "kudaku/BodyState",
                                                       "kudaku/SceneInfo", "kudaku/ToolFeedback",
                                                       "kudaku/ToolInput"] })) {
    const ch = reader.channelsById.get(m.channelId);
    const v = native[reader.schemasById.get(ch.schemaId).name].readMessage(m.data);
    if (ch.topic === "kudaku/SceneInfo") dt = v.dt;
    if (ch.topic === "kudaku/BodyTopology") topology.set(`${v.body_id}/${v.generation}`, v);
    if (ch.topic === "kudaku/ToolFeedback") feedback.set(`${v.tool_id}/${v.tick}`, v);
    if (ch.topic === "kudaku/ToolInput") inputs.set(m.publishTime, v);
    if (ch.topic !== "kudaku/BodyState") continue;
    const t = topology.get(`${v.body_id}/${v.generation}`);
    if (!t) continue;
    const ticks = bodyTicks.get(v.body_id) || [];
    if (ticks.length > 0 && v.tick >= ticks[0]) {
      if (!nativeTicks.has(v.body_id)) nativeTicks.set(v.body_id, []);
      nativeTicks.get(v.body_id).push(v.tick);
    }
    const e = bodies.get(`${v.body_id}/${v.tick}/${v.generation}`);
    if (!e) continue;
    const massAt = new Map();
    v.positions.forEach((p, i) => massAt.set(`${p.x},${p.y},${p.z}`, i));
    // Solid: the triangles of the surface revision the entity names, every one at the masses'
    // positions, the crack faces (amber) apart from the outside.
    if (e.triangles.length > 0) {
      const rev = meta(e, "surface_revision");
      const recorded = surfaceAt.get(`${v.body_id}/${v.generation}/${rev}`);
      if (rev === undefined || !recorded) fail(`body ${v.body_id} tick ${v.tick}: triangles of surface revision ${rev}, not recorded`);
      // A tool's faces are all grey: its triangles are compared without their kind.
      const tool = meta(e, "tool") === "true";
      const want = tool ? new Set([...recorded].map((k) => k.replace(/,[01]$/, ",*"))) : recorded;
      const got = new Set();
      for (const tl of e.triangles) {
        const crack = tl.color.r > 0.9 && tl.color.b < 0.3;
        if (tl.indices.length % 3 !== 0) fail(`body ${v.body_id}: ${tl.indices.length} triangle indices`);
        for (let k = 0; k < tl.indices.length; k += 3) {
          const m = [0, 1, 2].map((j) => {
            const p = tl.points[tl.indices[k + j]];
            const i = massAt.get(`${p.x},${p.y},${p.z}`);
            if (i === undefined) fail(`body ${v.body_id} tick ${v.tick}: a triangle point is no mass`);
            return i;
          });
          const key = `${m[0]},${m[1]},${m[2]},${tool ? "*" : crack ? 1 : 0}`;
          if (!want.has(key)) fail(`body ${v.body_id} tick ${v.tick}: triangle ${key} is not in surface revision ${rev}`);
          got.add(key);
          ++trianglesCompared;
        }
      }
      if (got.size !== want.size || meta(e, "surface_triangles") !== String(want.size))
        fail(`body ${v.body_id} tick ${v.tick}: ${got.size} triangles drawn, surface revision ${rev} has ${want.size}`);
      ++solidsCompared;
    }
    const wire = e.triangles.length === 0 || e.lines.length > 0;
    if (wire) ++wireCompared;
    // Once a body is drawn solid it stays solid within its generation (its surface is never
    // lost in a recording): only the frames before its first BodySurface are wire frames.
    const bodyKey = `${v.body_id}/${v.generation}`;
    if (e.triangles.length > 0) solidSince.add(bodyKey);
    else if (solidSince.has(bodyKey)) ++solidLost;
    // Solid only: the spheres are the masses without a spring left (debris), all of them.
    if (!wire) {
      const attached = new Set();
      v.spring_state.forEach((st, k) => {
        if (st !== 2) attached.add(t.springs[k].a), attached.add(t.springs[k].b);
      });
      const debris = v.positions.filter((p, i) => !attached.has(i)).length;
      if (e.spheres.length !== debris) fail(`body ${v.body_id} tick ${v.tick}: ${e.spheres.length} spheres drawn solid, ${debris} masses without springs`);
      for (const sp of e.spheres) {
        const p = sp.pose.position, i = massAt.get(`${p.x},${p.y},${p.z}`);
        if (i === undefined || attached.has(i)) fail(`body ${v.body_id} tick ${v.tick}: a sphere is no mass without springs`);
      }
    }
    // Spheres: the positions, float32 widened exactly.
    if (wire && e.spheres.length !== v.positions.length) fail(`body ${v.body_id} tick ${v.tick}: ${e.spheres.length} spheres, ${v.positions.length} masses`);
    if (wire)
      v.positions.forEach((p, i) => {
        const s = e.spheres[i].pose.position;
        if (s.x !== p.x || s.y !== p.y || s.z !== p.z) fail(`body ${v.body_id} tick ${v.tick}: sphere ${i} is not at mass ${i}`);
      });
    // Lines: every segment is a spring of the topology in the line's state, and all are there.
    const springOf = new Map(t.springs.map((sp, i) => [`${sp.a}-${sp.b}`, i]));
    const expected = [0, 0, 0];
    for (const st of v.spring_state) ++expected[Math.min(st, 2)];
    const lines = e.lines.slice();
    const seen = [0, 0];
    for (const line of lines) {
      const red = line.color.r > 0.9 && line.color.g < 0.2;
      const state = red ? 1 : 0;
      if (line.type !== 2) fail(`body ${v.body_id}: line type ${line.type}, not LINE_LIST`);
      for (let k = 0; k + 1 < line.indices.length; k += 2) {
        const end = (j) => {
          const p = line.points[line.indices[j]];
          const i = massAt.get(`${p.x},${p.y},${p.z}`);
          if (i === undefined) fail(`body ${v.body_id} tick ${v.tick}: a line point is no mass`);
          return i;
        };
        const a = end(k), b = end(k + 1);
        const s = springOf.get(`${Math.min(a, b)}-${Math.max(a, b)}`);
        if (s === undefined) fail(`body ${v.body_id}: segment ${a}-${b} is not a spring`);
        if (v.spring_state[s] !== state) fail(`body ${v.body_id}: spring ${s} in state ${v.spring_state[s]} drawn as ${state}`);
        ++seen[state];
        ++springsCompared;
      }
    }
    if (wire && (seen[0] !== expected[0] || seen[1] !== expected[1]))
      fail(`body ${v.body_id} tick ${v.tick}: lines hold ${seen} elastic/yielded springs, state has ${expected}`);
    if (meta(e, "springs_broken") !== String(expected[2])) fail(`body ${v.body_id}: springs_broken ${meta(e, "springs_broken")}, state has ${expected[2]}`);
    counted.elastic += expected[0];
    counted.yielded += expected[1];
    counted.broken += expected[2];
    ++statesCompared;
    bodies.delete(`${v.body_id}/${v.tick}/${v.generation}`);
  }
  if (bodies.size > 0) fail(`${bodies.size} body entities match no native BodyState`);

  // Thinning: one derived state per frame of simulated time the native states cover.
  const frame = (tick) => Math.floor(Number(tick) * (dt * rate));
  let framesChecked = 0;
  for (const [body, ticks] of bodyTicks) {
    const derivedFrames = ticks.map(frame);
    for (let i = 1; i < derivedFrames.length; ++i)
      if (ticks[i] > ticks[i - 1] && derivedFrames[i] <= derivedFrames[i - 1])
        fail(`body ${body}: ticks ${ticks[i - 1]} and ${ticks[i]} are in one frame`);
    const covered = new Set((nativeTicks.get(body) || []).map(frame));
    const got = new Set(derivedFrames);
    for (const f of covered) if (!got.has(f)) fail(`body ${body}: frame ${f} has native states but no derived one`);
    framesChecked += covered.size;
  }

  // Tool arrows and frames.
  let arrowsCompared = 0, arrowsBeforePosition = 0;
  for (const [tick, tool, e, logTime] of arrows) {
    const f = feedback.get(`${tool}/${tick}`);
    if (!f) continue;
    const mag = Math.hypot(f.force[0], f.force[1], f.force[2]);
    if (Math.abs(Number(meta(e, "force_magnitude_n")) - mag) > 1e-5 * Math.max(1, mag)) fail(`tool ${tool} tick ${tick}: force ${meta(e, "force_magnitude_n")}, feedback ${mag}`);
    const placed = firstPosition.has(tool) && firstPosition.get(tool) <= logTime;
    if (!placed) {
      if (e.arrows.length !== 0) fail(`tool ${tool} tick ${tick}: an arrow before any position of the tool`);
      ++arrowsBeforePosition;
      continue;
    }
    if (mag > 1e-9) {
      if (e.arrows.length !== 1) fail(`tool ${tool} tick ${tick}: force ${mag} N without an arrow`);
      const a = e.arrows[0];
      if (Math.abs(a.shaft_length + a.head_length - mag * forceScale) > 1e-9) fail(`tool ${tool} tick ${tick}: arrow length ${a.shaft_length + a.head_length} for ${mag} N`);
      ++arrowsCompared;
    }
  }
  let transformsCompared = 0;
  for (const [publishTime, t] of transforms) {
    const i = inputs.get(publishTime);
    if (!i) continue;
    if (t.child_frame_id !== `tool_${i.tool_id}` || t.parent_frame_id !== "world") fail(`frame ${t.parent_frame_id} -> ${t.child_frame_id}`);
    const p = t.translation;
    if (p.x !== i.position[0] || p.y !== i.position[1] || p.z !== i.position[2]) fail(`tool ${i.tool_id}: transform is not the ToolInput position`);
    ++transformsCompared;
  }
  if (statesCompared === 0) fail("no body entity compared with its BodyState");
  if ((counts["foxglove/tools"] || 0) > 0 && arrows.length === 0) fail("tool channel without entities");

  console.log(JSON.stringify({
    counts, definitions: compared, deletions, statesCompared, springsCompared, springs: counted,
    surfaceSamples, solidsCompared, trianglesCompared, wireCompared, solidLost,
    framesChecked, arrowsCompared, arrowsBeforePosition, transformsCompared, dt, rate,
  }));
}

main().catch((e) => fail(e.stack || String(e)));
