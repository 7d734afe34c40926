// Foxglove's published definitions of its well-known schemas (npm @foxglove/schemas), as OMG IDL
// parsed by @foxglove/omgidl-parser, and a member-by-member comparison with another parsed
// text (kudaku's client_examples/foxglove/foxglove_scene.idl). Shared by
// tests/recording/check_foxglove.cjs and tests/bridge/check_bridge.cjs.
"use strict";
const { parseIDL } = require("@foxglove/omgidl-parser");
const { foxgloveMessageSchemas } = require("@foxglove/schemas/internal");
const { generateOmgIdl } = require("@foxglove/schemas/dist/internal/generateOmgIdl");

// The package's definitions of `roots` and of everything they use, parsed.
function packageDefinitions(roots) {
  const seen = new Map();
  const visit = (schema) => {
    if (seen.has(schema.name)) return;
    seen.set(schema.name, schema);
    for (const f of schema.fields || []) {
      if (f.type.type === "nested") visit(f.type.schema);
      if (f.type.type === "enum") seen.set(f.type.enum.name, f.type.enum);
    }
  };
  for (const r of roots) visit(foxgloveMessageSchemas[r]);
  // Each generated file #includes its dependencies; here they are all in one text instead.
  const text = [...seen.values()]
    .map((s) => generateOmgIdl(s).replace(/^#include .*$/gm, ""))
    .join("\n");
  return parseIDL(text);
}

const MEMBER_KEYS = ["name", "type", "isComplex", "isArray", "arrayLengths", "arrayUpperBound",
                     "upperBound", "enumType", "isConstant", "value", "defaultValue"];

function compareDefinitions(ours, theirs, fail) {
  const byName = new Map(ours.map((d) => [d.name, d]));
  let members = 0;
  for (const t of theirs) {
    const o = byName.get(t.name);
    if (!o) fail(`kudaku's schema lacks ${t.name}`);
    if (o.aggregatedKind !== t.aggregatedKind)
      fail(`${t.name}: ${o.aggregatedKind} in kudaku's schema, ${t.aggregatedKind} in @foxglove/schemas`);
    if (o.definitions.length !== t.definitions.length)
      fail(`${t.name}: ${o.definitions.length} members in kudaku's schema, ${t.definitions.length} in @foxglove/schemas`);
    t.definitions.forEach((tm, i) => {
      const om = o.definitions[i];
      for (const k of MEMBER_KEYS)
        if (JSON.stringify(om[k]) !== JSON.stringify(tm[k]))
          fail(`${t.name} member ${i} (${tm.name}): ${k} is ${JSON.stringify(om[k])} in kudaku's schema, ${JSON.stringify(tm[k])} in @foxglove/schemas`);
      ++members;
    });
    byName.delete(t.name);
  }
  for (const name of byName.keys())
    if (name.startsWith("foxglove::")) fail(`kudaku's schema defines ${name}, which the package does not use here`);
  return { types: theirs.length, members };
}

// Compares two decoded values (bigints included).
function same(a, b) {
  const j = (v) => JSON.stringify(v, (k, x) => (typeof x === "bigint" ? x.toString() + "n" : x));
  return j(a) === j(b);
}

module.exports = { packageDefinitions, compareDefinitions, same };
