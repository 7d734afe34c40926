// Reads an MCAP file with @mcap/core (an MCAP reader that is not kudaku's code) and checks it
// against expectations given as JSON on the command line:
//   node check_mcap.cjs FILE.mcap '{"counts": {"kudaku/ToolCommand": 50, ...}, "exact": true}'
// (counts: per topic, exact or at least; types: schema name per topic; channels: how many;
// firstU32: the first uint32 of the first message per topic; compression: of every chunk, ""
// "zstd" or "lz4"; the report lists the Metadata records too).
// Prints a JSON report; exits 1 on the first mismatch.
"use strict";
const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
// The MCAP tools' own chunk decompression (zstd, lz4, bz2 as WebAssembly builds).
const { loadDecompressHandlers } = require("@mcap/support");

function fail(msg) {
  console.error("check_mcap: " + msg);
  process.exit(1);
}

async function main() {
  const [file, expectJson] = process.argv.slice(2);
  const expect = JSON.parse(expectJson || "{}");
  const bytes = new Uint8Array(fs.readFileSync(file));

  // 1. Linear read of every record, with CRC validation (chunks and data section).
  const decompressHandlers = await loadDecompressHandlers();
  const stream = new McapStreamReader({ validateCrcs: true, decompressHandlers });
  stream.append(bytes);
  const linearCounts = {};
  const channels = new Map();
  let sawFooter = false;
  let rec;
  while ((rec = stream.nextRecord()) !== undefined) {
    if (rec.type === "Channel") channels.set(rec.id, rec);
    if (rec.type === "Message") {
      const topic = channels.get(rec.channelId).topic;
      linearCounts[topic] = (linearCounts[topic] || 0) + 1;
    }
    if (rec.type === "Footer") sawFooter = true;
  }
  if (!sawFooter || !stream.done()) fail("stream reader did not reach the footer");

  // 2. Indexed read: footer, summary, statistics, chunk indexes, messages through the index.
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  if (reader.header.profile !== "") fail("profile is not empty");
  const schemas = {};
  for (const s of reader.schemasById.values()) {
    if (s.encoding !== "omgidl") fail(`schema ${s.name}: encoding ${s.encoding}`);
    const text = new TextDecoder().decode(s.data);
    // kudaku's own types (idl/kudaku.idl) and the derived scene channels' Foxglove types
    // (client_examples/foxglove/foxglove_scene.idl, checked by check_foxglove.cjs).
    const module = s.name.startsWith("foxglove::") ? "foxglove" : "kudaku";
    if (!text.includes(`module ${module}`)) fail(`schema ${s.name}: data is not ${module}'s IDL`);
    const short = s.name.replace(/^(kudaku|foxglove)::/, "");
    if (!new RegExp(`struct ${short}\\b`).test(text)) fail(`schema ${s.name} not in its IDL`);
    schemas[s.id] = s.name;
  }
  const indexedCounts = {};
  const firstBytes = {};
  for await (const m of reader.readMessages()) {
    const ch = reader.channelsById.get(m.channelId);
    indexedCounts[ch.topic] = (indexedCounts[ch.topic] || 0) + 1;
    if (!(ch.topic in firstBytes)) firstBytes[ch.topic] = Array.from(m.data.subarray(0, 8));
    if (m.publishTime === 0n || m.logTime === 0n) fail(`${ch.topic}: zero time`);
  }
  const stats = reader.statistics;
  if (!stats) fail("no Statistics record");
  const statCounts = {};
  const channelInfo = {};
  for (const [id, ch] of reader.channelsById) {
    if (ch.messageEncoding !== "cdr") fail(`channel ${ch.topic}: encoding ${ch.messageEncoding}`);
    statCounts[ch.topic] = Number(stats.channelMessageCounts.get(id) || 0n);
    channelInfo[ch.topic] = schemas[ch.schemaId];
  }
  const compressions = [...new Set(reader.chunkIndexes.map((c) => c.compression))];
  if (expect.compression !== undefined &&
      (compressions.length !== 1 || compressions[0] !== expect.compression))
    fail(`chunk compression ${JSON.stringify(compressions)}, expected ${expect.compression}`);
  const metadata = [];
  for await (const m of reader.readMetadata())
    metadata.push({ name: m.name, metadata: Object.fromEntries(m.metadata) });
  if (metadata.length !== Number(stats.metadataCount))
    fail(`${metadata.length} metadata records, statistics say ${stats.metadataCount}`);
  const report = {
    messageCount: Number(stats.messageCount),
    chunks: reader.chunkIndexes.length,
    compressions, metadata,
    linearCounts, indexedCounts, statCounts, channelInfo, firstBytes,
  };
  for (const [topic, n] of Object.entries(expect.counts || {})) {
    for (const [what, counts] of [["linear", linearCounts], ["indexed", indexedCounts],
                                   ["statistics", statCounts]]) {
      const got = counts[topic] || 0;
      if (expect.exact ? got !== n : got < n) fail(`${topic}: ${what} count ${got}, expected ${n}`);
    }
  }
  if (expect.channels !== undefined && reader.channelsById.size !== expect.channels)
    fail(`${reader.channelsById.size} channels, expected ${expect.channels}`);
  for (const [topic, type] of Object.entries(expect.types || {}))
    if (channelInfo[topic] !== type) fail(`${topic}: schema ${channelInfo[topic]}, expected ${type}`);
  // First message's first field after the 4-byte encapsulation header (uint32 LE), e.g. a key.
  for (const [topic, v] of Object.entries(expect.firstU32 || {})) {
    const b = firstBytes[topic];
    if (!b) fail(`${topic}: no message`);
    if (b[0] !== 0 || ![1, 7, 9].includes(b[1])) fail(`${topic}: not little-endian XCDR: ${b}`);
    const got = b[4] | (b[5] << 8) | (b[6] << 16) | (b[7] << 24);
    if (got !== v) fail(`${topic}: first uint32 ${got}, expected ${v}`);
  }
  console.log(JSON.stringify(report));
}

main().catch((e) => fail(e.stack || String(e)));
