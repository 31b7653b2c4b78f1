// The third-party judge of nrmc's MCAP recordings (tests/recorder/mcap_judge_test.cc):
// @mcap/core reads the file and @foxglove/omgidl-parser + @foxglove/omgidl-serialization
// decode every message of every channel from the schemas the file carries.
//
//   node mcap_judge.js full FILE EXPECTED.jsonl
//     The indexed reader (summary, chunk indexes, CRCs checked); every message of
//     every channel decoded; each recorded sample equal, field by field, to what the
//     C++ side printed (`nrmc-record inspect --json`); each Foxglove view message
//     checked against the graph samples it was made from.
//   node mcap_judge.js damaged FILE
//     The file must be reported (the indexed reader or its CRC checks throw).
//   node mcap_judge.js truncated FILE EXPECTED.jsonl
//     The indexed reader must refuse it; the stream reader (CRCs checked) yields its
//     whole messages, which must equal the first ones the C++ side printed.
// Prints "judge: ..." lines; exit 0 when the claim holds, 1 with the reason.
"use strict";
const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");
const { fnv1a32, same } = require("./judge_values.js");

function fail(msg) {
  console.log(`judge: FAILED: ${msg}`);
  process.exit(1);
}

function fileReadable(path) {
  const fd = fs.openSync(path, "r");
  const size = BigInt(fs.fstatSync(fd).size);
  return {
    size: async () => size,
    read: async (offset, length) => {
      const buf = Buffer.alloc(Number(length));
      const n = fs.readSync(fd, buf, 0, Number(length), Number(offset));
      if (n !== Number(length)) throw new Error(`short read at ${offset}`);
      return new Uint8Array(buf.buffer, buf.byteOffset, n);
    },
  };
}

function decoders(schemasById, channelsById) {
  const byChannel = new Map();
  for (const [id, channel] of channelsById) {
    const schema = schemasById.get(channel.schemaId);
    if (channel.messageEncoding !== "cdr") fail(`channel ${channel.topic}: message encoding ${channel.messageEncoding}`);
    if (!schema || schema.encoding !== "omgidl") fail(`channel ${channel.topic}: no omgidl schema`);
    const text = new TextDecoder().decode(schema.data);
    if (text.includes("#include")) fail(`schema ${schema.name} is not self-contained`);
    const reader = new MessageReader(schema.name, parseIDL(text));
    byChannel.set(id, { topic: channel.topic, schema: schema.name, reader });
  }
  return byChannel;
}

function loadExpected(path) {
  const samples = new Map();
  let end = null;
  for (const line of fs.readFileSync(path, "utf8").split("\n")) {
    if (!line) continue;
    const j = JSON.parse(line);
    if (j.end) end = j.end;
    else samples.set(`${j.topic}#${j.sequence}`, j);
  }
  return { samples, end };
}

const near = (a, b, tol) => Math.abs(a - b) <= tol * Math.max(1, Math.abs(b));
const time = (t) => BigInt(t.sec) * 1000000000n + BigInt(t.nsec);

// The Foxglove views against the graph samples they come from (docs/design.md, "Recordings").
function checkViews(byTopic) {
  const get = (t) => byTopic.get(t) || [];
  const images = get("nrmc/camera/image"), raw = get("foxglove/camera/image"), poses = get("foxglove/camera/pose");
  const features = get("nrmc/vision/features"), marks = get("foxglove/features");
  const truths = get("nrmc/camera/ground_truth"), residuals = get("foxglove/residual");
  const predictions = get("nrmc/control/prediction"), predicted = get("foxglove/prediction");
  if (raw.length !== images.length || poses.length !== images.length) fail(`${raw.length} RawImage, ${poses.length} FrameTransform for ${images.length} images`);
  for (let k = 0; k < images.length; ++k) {
    const im = images[k], r = raw[k], p = poses[k];
    const n = im.width * im.height;
    if (time(r.timestamp) !== im.stamps.capture_ns || r.width !== im.width || r.height !== im.height || r.step !== im.width || r.encoding !== "mono8")
      fail(`RawImage #${k} does not describe image #${k}`);
    if (r.data.length !== n || Buffer.compare(Buffer.from(r.data), Buffer.from(im.pixels.subarray(0, n))) !== 0) fail(`RawImage #${k}: pixels differ`);
    const R = im.state.pose.rotation, t = im.state.pose.translation;
    for (let i = 0; i < 3; ++i) {
      const want = -(R[i] * t[0] + R[3 + i] * t[1] + R[6 + i] * t[2]);  // -R^T t
      if (!near(p.translation[["x", "y", "z"][i]], want, 1e-12)) fail(`FrameTransform #${k}: translation`);
    }
    const { x, y, z, w } = p.rotation;
    // R(q) = R_wc = R^T: compare column 0 of R(q) with row 0 of R.
    if (!near(1 - 2 * (y * y + z * z), R[0], 1e-9) || !near(2 * (x * y + z * w), R[1], 1e-9) || !near(2 * (x * z - y * w), R[2], 1e-9))
      fail(`FrameTransform #${k}: rotation`);
    if (p.parent_frame_id !== "world" || p.child_frame_id !== "camera") fail(`FrameTransform #${k}: frames`);
  }
  if (marks.length !== features.length) fail(`${marks.length} feature annotations for ${features.length} features`);
  for (let k = 0; k < features.length; ++k) {
    const valid = features[k].points.filter((q) => q.valid);
    const pts = marks[k].points[0].points;
    if (pts.length !== valid.length) fail(`annotations #${k}: ${pts.length} points for ${valid.length} features`);
    for (let i = 0; i < valid.length; ++i)
      if (pts[i].x !== valid[i].u + 0.5 || pts[i].y !== valid[i].v + 0.5) fail(`annotations #${k}: point ${i}`);
  }
  if (residuals.length !== truths.length) fail(`${residuals.length} residuals for ${truths.length} ground truths`);
  for (let k = 0; k < truths.length; ++k) {
    const g = truths[k], r = residuals[k];
    if (r.frame !== g.frame || r.t !== g.t || r.residual_px !== g.residual_px || r.passive_px !== g.passive_px || r.cancelling !== (g.phase === 2))
      fail(`residual #${k} is not ground truth #${k}`);
  }
  const usable = predictions.filter((p) => p.usable).length;
  if (predicted.length === 0 || predicted.length > usable) fail(`${predicted.length} prediction annotations for ${usable} usable predictions`);
  return `views: ${raw.length} images, ${poses.length} poses, ${marks.length} feature and ${predicted.length} prediction annotations, ${residuals.length} residuals match the samples`;
}

async function full(file, expectedPath) {
  const expected = loadExpected(expectedPath);
  const reader = await McapIndexedReader.Initialize({ readable: fileReadable(file) });
  const dec = decoders(reader.schemasById, reader.channelsById);
  const counts = new Map(), byTopic = new Map();
  let compared = 0, messages = 0;
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const d = dec.get(m.channelId);
    const value = d.reader.readMessage(m.data);
    ++messages;
    counts.set(d.topic, (counts.get(d.topic) || 0) + 1);
    if (!byTopic.has(d.topic)) byTopic.set(d.topic, []);
    byTopic.get(d.topic)[m.sequence] = value;
    if (!d.topic.startsWith("nrmc/")) continue;
    if (m.data[0] !== 0 || m.data[1] !== 1) fail(`${d.topic} #${m.sequence}: encapsulation ${m.data[0]} ${m.data[1]}, not CDR_LE (XCDR1)`);
    const e = expected.samples.get(`${d.topic}#${m.sequence}`);
    if (!e) fail(`${d.topic} #${m.sequence}: not printed by the C++ side`);
    if (String(m.logTime) !== e.log_time || String(m.publishTime) !== e.publish_time) fail(`${d.topic} #${m.sequence}: times differ`);
    const r = same(e.value, value, `${d.topic} #${m.sequence}`);
    if (r !== true) fail(r);
    ++compared;
  }
  if (compared !== expected.samples.size) fail(`${compared} samples decoded, the C++ side printed ${expected.samples.size}`);
  const stats = reader.statistics;
  if (!stats || Number(stats.messageCount) !== messages) fail(`statistics: ${stats && stats.messageCount} messages, read ${messages}`);
  console.log(`judge: indexed reader: ${reader.chunkIndexes.length} chunks, ${reader.channelsById.size} channels, ${messages} messages, CRCs checked`);
  console.log(`judge: ${compared} recorded samples decoded with the omgidl decoder equal the C++ side's values`);
  console.log(`judge: ${[...counts].map(([t, n]) => `${t} ${n}`).join(", ")}`);
  console.log(`judge: ${checkViews(byTopic)}`);
}

async function damaged(file) {
  try {
    const reader = await McapIndexedReader.Initialize({ readable: fileReadable(file) });
    const dec = decoders(reader.schemasById, reader.channelsById);
    let n = 0;
    for await (const m of reader.readMessages({ validateCrcs: true })) {
      dec.get(m.channelId).reader.readMessage(m.data);
      ++n;
    }
    fail(`read ${n} messages of a damaged file without an error`);
  } catch (e) {
    console.log(`judge: reported: ${e.message}`);
  }
}

async function truncated(file, expectedPath) {
  try {
    await McapIndexedReader.Initialize({ readable: fileReadable(file) });
    fail("the indexed reader opened a truncated file");
  } catch (e) {
    console.log(`judge: indexed reader refuses it: ${e.message}`);
  }
  const expected = loadExpected(expectedPath);
  const stream = new McapStreamReader({ validateCrcs: true });
  stream.append(new Uint8Array(fs.readFileSync(file)));
  const schemas = new Map(), channels = new Map();
  let dec = null, compared = 0;
  for (let rec; (rec = stream.nextRecord()) !== undefined;) {
    if (rec.type === "Schema") schemas.set(rec.id, rec);
    if (rec.type === "Channel") {
      channels.set(rec.id, rec);
      dec = null;
    }
    if (rec.type !== "Message") continue;
    dec = dec || decoders(schemas, channels);
    const d = dec.get(rec.channelId);
    const value = d.reader.readMessage(rec.data);
    if (!d.topic.startsWith("nrmc/")) continue;
    const e = expected.samples.get(`${d.topic}#${rec.sequence}`);
    if (!e) fail(`${d.topic} #${rec.sequence}: not printed by the C++ side`);
    const r = same(e.value, value, `${d.topic} #${rec.sequence}`);
    if (r !== true) fail(r);
    ++compared;
  }
  if (stream.done()) fail("the stream reader saw a complete file");
  if (compared === 0 || compared !== expected.samples.size) fail(`${compared} whole samples, the C++ side printed ${expected.samples.size}`);
  console.log(`judge: stream reader: ${compared} whole samples before the cut, equal to the C++ side's; ${stream.bytesRemaining()} bytes of a torn record left`);
}

const [mode, file, expected] = process.argv.slice(2);
const run = { full, damaged, truncated }[mode];
if (!run || !file) fail("usage: node mcap_judge.js full|damaged|truncated FILE [EXPECTED.jsonl]");
run(file, expected).catch((e) => fail(e.stack || String(e)));
