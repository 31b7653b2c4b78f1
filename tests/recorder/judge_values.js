// What the third-party judges (tests/recorder/mcap_judge.js, tests/bridge/ws_judge.js)
// share: comparing a value decoded by @foxglove/omgidl-serialization with the C++
// side's JSON of the same sample (`nrmc-record inspect --json`, recorder/sample_json.h:
// 64-bit integers and non-finite numbers as strings, octet arrays as
// {"fnv1a32", "length"}).
"use strict";

function fnv1a32(bytes) {
  let h = 2166136261;
  for (const b of bytes) h = Math.imul(h ^ b, 16777619) >>> 0;
  return h;
}

// Octets kept as their length and FNV-1a only (a judge that holds many images).
class Digest {
  constructor(bytes) {
    this.length = bytes.length;
    this.fnv1a32 = fnv1a32(bytes);
  }
}

// Compares the C++ side's JSON value with the decoded one, field by field.
function same(expected, decoded, where) {
  if (typeof expected === "string") {
    if (typeof decoded === "bigint") return String(decoded) === expected || `${where}: ${decoded} != ${expected}`;
    if (typeof decoded === "number" && ["NaN", "Infinity", "-Infinity"].includes(expected))
      return String(decoded) === expected || `${where}: ${decoded} != ${expected}`;
    return decoded === expected || `${where}: ${JSON.stringify(decoded)} != ${JSON.stringify(expected)}`;
  }
  if (typeof expected === "number" || typeof expected === "boolean")
    return decoded === expected || `${where}: ${decoded} != ${expected}`;
  if (Array.isArray(expected)) {
    if (decoded == null || decoded.length !== expected.length)
      return `${where}: length ${decoded == null ? "none" : decoded.length} != ${expected.length}`;
    for (let i = 0; i < expected.length; ++i) {
      const r = same(expected[i], decoded[i], `${where}[${i}]`);
      if (r !== true) return r;
    }
    return true;
  }
  if (expected && typeof expected === "object") {
    if (decoded instanceof Uint8Array && "fnv1a32" in expected) {
      if (decoded.length !== expected.length) return `${where}: ${decoded.length} octets != ${expected.length}`;
      return fnv1a32(decoded) === expected.fnv1a32 || `${where}: the octets differ (FNV-1a)`;
    }
    if (decoded instanceof Digest && "fnv1a32" in expected) {
      if (decoded.length !== expected.length) return `${where}: ${decoded.length} octets != ${expected.length}`;
      return decoded.fnv1a32 === expected.fnv1a32 || `${where}: the octets differ (FNV-1a)`;
    }
    if (decoded == null || typeof decoded !== "object") return `${where}: not a struct`;
    const ek = Object.keys(expected).sort().join(","), dk = Object.keys(decoded).sort().join(",");
    if (ek !== dk) return `${where}: fields {${dk}} != {${ek}}`;
    for (const k of Object.keys(expected)) {
      const r = same(expected[k], decoded[k], `${where}.${k}`);
      if (r !== true) return r;
    }
    return true;
  }
  return `${where}: unexpected ${JSON.stringify(expected)}`;
}

module.exports = { Digest, fnv1a32, same };
