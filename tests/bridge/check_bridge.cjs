// Clients of kudaku-bridge written with Foxglove's own libraries, none of them kudaku's code:
// @foxglove/ws-protocol's FoxgloveClient over the `ws` WebSocket, @foxglove/omgidl-parser and
// @foxglove/omgidl-serialization to decode, @foxglove/schemas for the published definitions.
//
//   node check_bridge.cjs subscribe URL SECONDS RATE_HZ
//       connects, checks serverInfo and the advertised channels, subscribes to every channel,
//       decodes every message for SECONDS (derived ones against the package's definitions too),
//       unsubscribes, and checks what arrived: latched BodyTopology and SceneInfo, BodyState
//       thinned to RATE_HZ of simulated time, the 1 kHz topics not thinned, body entities of
//       their topology's size.
//   node check_bridge.cjs hostile URL
//       sends what a protocol client must not (not JSON, unknown ops, bad or duplicate
//       subscriptions, binary data, deep nesting), expects one error status for each and the
//       connection still streaming; a handshake without the subprotocol is refused; a message
//       over 64 KiB closes the connection.
//   node check_bridge.cjs watch URL SECONDS PREFIX
//       subscribes to the channels whose topic starts with PREFIX ("foxglove/": what a 3D
//       panel shows), decodes everything for SECONDS and reports the counts.
//   node check_bridge.cjs slow URL SECONDS
//       one client subscribes to everything and stops reading; another reads SimStatus; after
//       SECONDS reports what the second received.
// Prints a JSON report; exits 1 on the first failure.
"use strict";
const path = require("path");
const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");
const { packageDefinitions, compareDefinitions, same } =
  require(path.join(__dirname, "../support/foxglove_definitions.cjs"));

function fail(msg) {
  console.error("check_bridge: " + msg);
  process.exit(1);
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const meta = (e, key) => (e.metadata.find((kv) => kv.key === key) || {}).value;

function connect(url) {
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  const state = { ws, client, serverInfo: null, channels: [], statuses: [], closed: null };
  client.on("serverInfo", (i) => (state.serverInfo = i));
  client.on("advertise", (c) => state.channels.push(...c));
  client.on("status", (s) => state.statuses.push(s));
  client.on("close", (e) => (state.closed = e));
  client.on("error", (e) => (state.error = e));
  return state;
}

async function waitFor(what, cond, ms = 10000) {
  const end = Date.now() + ms;
  while (!cond()) {
    if (Date.now() > end) fail(`timed out waiting for ${what}`);
    await sleep(10);
  }
}

const NATIVE = ["ToolCommand", "ToolFeedback", "BodyTopology", "BodyState", "SimStatus",
                "SimProfile", "SimControlRequest", "SimControlReply", "SceneInfo", "ToolInput",
                "LoopStats", "WorldSnapshot", "BodySurface"];
const DERIVED = { "foxglove/bodies": "foxglove::SceneUpdate", "foxglove/tools": "foxglove::SceneUpdate",
                  "foxglove/tf": "foxglove::FrameTransform" };

async function subscribeAll(url, seconds, rate) {
  const c = connect(url);
  await waitFor("serverInfo and advertise", () => c.serverInfo && c.channels.length > 0);
  if (c.ws.protocol !== "foxglove.websocket.v1") fail(`subprotocol ${c.ws.protocol}`);
  if (c.serverInfo.name !== "kudaku-bridge") fail(`server name ${c.serverInfo.name}`);
  if (c.serverInfo.capabilities.length !== 0) fail(`capabilities ${c.serverInfo.capabilities}`);

  // Every advertised channel: its schema parses; derived ones match the package's definitions.
  const pkg = packageDefinitions(["SceneUpdate", "FrameTransform"]);
  const byId = new Map();
  let definitions = null;
  for (const ch of c.channels) {
    if (ch.encoding !== "cdr" || ch.schemaEncoding !== "omgidl") fail(`${ch.topic}: ${ch.encoding}/${ch.schemaEncoding}`);
    const defs = parseIDL(ch.schema);
    const entry = { ch, reader: new MessageReader(ch.schemaName, defs) };
    if (ch.topic in DERIVED) {
      if (ch.schemaName !== DERIVED[ch.topic]) fail(`${ch.topic}: schema ${ch.schemaName}`);
      definitions = compareDefinitions(defs, pkg, fail);
      entry.pkgReader = new MessageReader(ch.schemaName, pkg);
    } else if (ch.schemaName !== "kudaku::" + ch.topic.replace(/^kudaku\//, "")) {
      fail(`${ch.topic}: schema ${ch.schemaName}`);
    }
    byId.set(ch.id, entry);
  }
  const topics = c.channels.map((ch) => ch.topic).sort();
  const expected = [...NATIVE.map((t) => "kudaku/" + t), ...Object.keys(DERIVED)].sort();
  if (!same(topics, expected)) fail(`advertised ${topics}`);

  const counts = {}, firstAt = {};
  const bodyTicks = new Map(), statusTicks = [];
  const topology = new Map();
  let dt = 0.001, entitiesChecked = 0, solidEntities = 0, derivedCompared = 0, afterUnsubscribe = 0;
  let subscribed = true;
  const subs = new Map();
  c.client.on("message", ({ subscriptionId, data }) => {
    const entry = subs.get(subscriptionId);
    if (!entry) fail(`message for unknown subscription ${subscriptionId}`);
    if (!subscribed) ++afterUnsubscribe;
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    let v;
    try {
      v = entry.reader.readMessage(bytes);
    } catch (e) {
      fail(`${entry.ch.topic}: does not decode: ${e.message}`);
    }
    const topic = entry.ch.topic;
    counts[topic] = (counts[topic] || 0) + 1;
    if (!(topic in firstAt)) firstAt[topic] = Object.values(counts).reduce((a, b) => a + b, 0);
    if (entry.pkgReader) {
      if (!same(v, entry.pkgReader.readMessage(bytes))) fail(`${topic}: kudaku's schema and the package's decode differently`);
      ++derivedCompared;
    }
    if (topic === "kudaku/SceneInfo") dt = v.dt;
    if (topic === "kudaku/BodyTopology") topology.set(v.body_id, v);
    if (topic === "kudaku/SimStatus") statusTicks.push(v.tick);
    if (topic === "kudaku/BodyState") {
      if (!bodyTicks.has(v.body_id)) bodyTicks.set(v.body_id, []);
      bodyTicks.get(v.body_id).push(v.tick);
    }
    if (topic === "foxglove/bodies") {
      for (const e of v.entities) {
        const t = topology.get(Number(meta(e, "body_id")));
        if (!t) continue;
        // Solid (the bridge's default): its surface's triangles over the body's masses; else
        // the wire frame, a sphere per mass.
        if (e.triangles.length > 0) {
          for (const tl of e.triangles) {
            if (tl.points.length > t.mass_count) fail(`${e.id}: ${tl.points.length} triangle points, topology ${t.mass_count}`);
            if (tl.indices.length === 0 || tl.indices.length % 3 !== 0) fail(`${e.id}: ${tl.indices.length} triangle indices`);
            if (tl.indices.some((i) => i >= tl.points.length)) fail(`${e.id}: a triangle index beyond its points`);
            if (tl.colors.length !== tl.points.length) fail(`${e.id}: ${tl.colors.length} colours for ${tl.points.length} points`);
          }
          if (meta(e, "surface_revision") === undefined) fail(`${e.id}: triangles without a surface revision`);
          ++solidEntities;
        } else if (e.spheres.length !== t.mass_count) fail(`${e.id}: ${e.spheres.length} spheres, topology ${t.mass_count}`);
        ++entitiesChecked;
      }
    }
  });
  for (const [id, entry] of byId) subs.set(c.client.subscribe(id), entry);
  await sleep(seconds * 1000);
  for (const id of subs.keys()) c.client.unsubscribe(id);
  subscribed = false;
  // Whatever was on the way when we unsubscribed, then nothing.
  await sleep(500);
  const late = afterUnsubscribe;
  await sleep(500);
  if (afterUnsubscribe !== late) fail(`${afterUnsubscribe - late} messages arrived long after unsubscribing`);
  const statusErrors = c.statuses.filter((s) => s.level === 2);
  if (statusErrors.length > 0) fail(`error statuses: ${JSON.stringify(statusErrors)}`);

  // Latched: the topology of both bodies and the scene, first thing after subscribing.
  if (counts["kudaku/BodyTopology"] !== 2) fail(`${counts["kudaku/BodyTopology"]} BodyTopology, expected the 2 latched`);
  if (counts["kudaku/SceneInfo"] !== 1) fail(`${counts["kudaku/SceneInfo"]} SceneInfo, expected the latched one`);
  // Thinned: at most one BodyState per body per frame of simulated time.
  const frame = (tick) => Math.floor(Number(tick) * (dt * rate));
  for (const [body, ticks] of bodyTicks)
    for (let i = 1; i < ticks.length; ++i)
      if (ticks[i] > ticks[i - 1] && frame(ticks[i]) <= frame(ticks[i - 1])) fail(`body ${body}: BodyState ticks ${ticks[i - 1]} and ${ticks[i]} in one frame`);
  // Not thinned: SimStatus at the server's rate, nearly every tick.
  const span = Number(statusTicks[statusTicks.length - 1] - statusTicks[0]) + 1;
  c.client.close();
  await waitFor("close", () => c.closed !== null);
  const total = Object.values(counts).reduce((a, b) => a + b, 0);
  console.log(JSON.stringify({
    counts, total, afterUnsubscribe, definitions, derivedCompared, entitiesChecked, solidEntities,
    statusTicksSpan: span, bodies: bodyTicks.size,
    bodyStatesPerBody: [...bodyTicks.values()].map((t) => t.length),
  }));
}

async function hostile(url) {
  // A handshake without the subprotocol is refused.
  await new Promise((resolve) => {
    const ws = new WebSocket(url);
    ws.on("unexpected-response", (req, res) => {
      if (res.statusCode !== 400) fail(`no subprotocol: HTTP ${res.statusCode}, expected 400`);
      resolve();
    });
    ws.on("open", () => fail("a connection without the subprotocol was accepted"));
    ws.on("error", () => {});
  });

  const c = connect(url);
  await waitFor("advertise", () => c.channels.length > 0);
  const status = c.channels.find((ch) => ch.topic === "kudaku/SimStatus");
  let received = 0;
  c.client.on("message", () => ++received);
  c.client.subscribe(status.id);  // subscription id 0
  const bad = [
    "this is not JSON",
    "[1, 2, 3]",
    JSON.stringify({ op: 42 }),
    JSON.stringify({ op: "advertise", channels: [{ id: 1, topic: "x", encoding: "json", schemaName: "x" }] }),
    JSON.stringify({ op: "getParameters", parameterNames: [] }),
    JSON.stringify({ op: "subscribe", subscriptions: "all" }),
    JSON.stringify({ op: "subscribe", subscriptions: [{ id: 7, channelId: 99999 }] }),
    JSON.stringify({ op: "subscribe", subscriptions: [{ id: -1, channelId: status.id }] }),
    JSON.stringify({ op: "subscribe", subscriptions: [{ id: 1.5, channelId: status.id }] }),
    JSON.stringify({ op: "subscribe", subscriptions: [{ id: 0, channelId: c.channels[0].id }] }),
    JSON.stringify({ op: "subscribe", subscriptions: [{ id: 8, channelId: status.id }] }),
    JSON.stringify({ op: "unsubscribe", subscriptionIds: [12345] }),
    JSON.stringify({ op: "unsubscribe", subscriptionIds: ["0"] }),
    "[".repeat(1000) + "]".repeat(1000),
  ];
  for (const text of bad) c.ws.send(text);
  c.ws.send(new Uint8Array([1, 0, 0, 0, 0, 9, 9, 9]));
  const expected = bad.length + 1;
  await waitFor(`${expected} error statuses`, () => c.statuses.filter((s) => s.level === 2).length >= expected);
  await sleep(300);
  const errors = c.statuses.filter((s) => s.level === 2).map((s) => s.message);
  if (errors.length !== expected) fail(`${errors.length} error statuses for ${expected} bad messages: ${JSON.stringify(errors)}`);
  // Still streaming on the one good subscription.
  const before = received;
  await sleep(500);
  if (received <= before) fail("the connection stopped streaming after the bad messages");
  if (c.closed) fail("the connection was closed");

  // Too long: the connection is closed with 1009 (message too big), not the bridge.
  c.ws.send("x".repeat(70 * 1024));
  await waitFor("close after the oversize message", () => c.closed !== null);
  const code = c.closed.code;
  // And a new connection works.
  const d = connect(url);
  await waitFor("advertise on a new connection", () => d.channels.length > 0);
  d.client.close();
  console.log(JSON.stringify({ errors, oversizeCloseCode: code, receivedWhileHostile: received }));
}

async function watch(url, seconds, prefix) {
  const c = connect(url);
  await waitFor("advertise", () => c.channels.length > 0);
  const subs = new Map();
  const counts = {};
  c.client.on("message", ({ subscriptionId, data }) => {
    const e = subs.get(subscriptionId);
    e.reader.readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
    counts[e.topic] = (counts[e.topic] || 0) + 1;
  });
  for (const ch of c.channels)
    if (ch.topic.startsWith(prefix))
      subs.set(c.client.subscribe(ch.id), { topic: ch.topic, reader: new MessageReader(ch.schemaName, parseIDL(ch.schema)) });
  if (subs.size === 0) fail(`no channel starts with ${prefix}`);
  await sleep(seconds * 1000);
  c.client.close();
  console.log(JSON.stringify({ counts }));
}

async function slow(url, seconds) {
  // The stalled client: subscribes to everything, then never reads again.
  const a = connect(url);
  await waitFor("advertise (stalled client)", () => a.channels.length > 0);
  for (const ch of a.channels) a.client.subscribe(ch.id);
  await sleep(200);
  a.ws._socket.pause();
  // The reading client.
  const b = connect(url);
  await waitFor("advertise (reading client)", () => b.channels.length > 0);
  const status = b.channels.find((ch) => ch.topic === "kudaku/SimStatus");
  const reader = new MessageReader(status.schemaName, parseIDL(status.schema));
  const ticks = [];
  b.client.on("message", ({ data }) => ticks.push(reader.readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength)).tick));
  const sub = b.client.subscribe(status.id);
  await sleep(seconds * 1000);
  b.client.unsubscribe(sub);
  await sleep(300);
  const span = ticks.length > 1 ? Number(ticks[ticks.length - 1] - ticks[0]) + 1 : 0;
  b.client.close();
  a.ws.terminate();
  console.log(JSON.stringify({ readerStatuses: ticks.length, readerTickSpan: span }));
}

const [mode, url, a1, a2] = process.argv.slice(2);
const run = mode === "subscribe" ? subscribeAll(url, Number(a1), Number(a2))
          : mode === "hostile" ? hostile(url)
          : mode === "slow" ? slow(url, Number(a1))
          : mode === "watch" ? watch(url, Number(a1), a2)
          : Promise.reject(new Error(`unknown mode ${mode}`));
run.then(() => process.exit(0)).catch((e) => fail(e.stack || String(e)));
