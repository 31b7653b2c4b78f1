// The third-party judge of nrmc-bridge (tests/bridge/judge_test.cc): Foxglove's
// own WebSocket protocol client (@foxglove/ws-protocol over ws) connects to the bridge,
// lists the channels and decodes what it receives with @foxglove/omgidl-parser +
// @foxglove/omgidl-serialization from the schemas the bridge advertised.
//
//   node ws_judge.js live URL DIR
//     Connects, checks every advertised channel (cdr, an omgidl schema that parses and
//     builds a decoder), prints "judge: channel ID TOPIC SCHEMA" for each and
//     "judge: connected"; waits for DIR/go; subscribes to the twist, the image and the
//     views foxglove/camera/image, foxglove/features and foxglove/residual ("judge:
//     subscribed"), keeps every message; when DIR/expected.jsonl appears (what
//     `nrmc-record inspect --json` printed of a recording of the same run) it
//     unsubscribes from the image and its view ("judge: unsubscribed from the image"),
//     waits 1 s, closes, decodes what it received and compares: each twist, image (640 x
//     480) and residual equals, field by field, a recorded sample of its frame; each
//     RawImage is the recorded image of its capture time (mono8, its pixels), each
//     feature annotation the recorded features of its capture time; twist frames and
//     each channel's receive timestamps never go back. The recorder may lose samples of
//     a keep-last writer when it lags: those are counted, and at least 90 % (and 20)
//     of each channel's messages must have been compared.
//   node ws_judge.js slow URL SECONDS [DIR]
//     Subscribes to the image, then stops reading its socket for SECONDS (the bridge's
//     queue for it must fill and drop), then destroys the socket without a close.
//   node ws_judge.js hostile URL
//     Malformed and unoffered client messages each get an error status and the
//     connection stays usable; a handshake without the subprotocol is refused; an
//     oversized message closes only that connection; 32 clients are served at once and a
//     33rd is refused (503); the bridge serves a new client after.
//   node ws_judge.js wait URL
//     Stays connected until the bridge closes the connection (its SIGINT: 1001).
// Prints "judge: ..." lines; exit 0 when the claim holds, 1 with the reason.
"use strict";
const fs = require("fs");
const path = require("path");
const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");
const { Digest, same } = require(path.join(__dirname, "..", "recorder", "judge_values.js"));

function fail(msg) {
  console.log(`judge: FAILED: ${msg}`);
  process.exit(1);
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
async function waitFor(pred, ms, what) {
  const end = Date.now() + ms;
  while (!pred()) {
    if (Date.now() > end) fail(`timed out waiting for ${what}`);
    await sleep(20);
  }
}

// Octets kept as digests (the C++ side prints them so) and other typed arrays copied
// out of the message's buffer, so hundreds of images fit in memory.
function compact(v) {
  if (v instanceof Uint8Array) return new Digest(v);
  if (ArrayBuffer.isView(v)) return Array.from(v);
  if (Array.isArray(v)) return v.map(compact);
  if (v && typeof v === "object") {
    const out = {};
    for (const k of Object.keys(v)) out[k] = compact(v[k]);
    return out;
  }
  return v;
}

function connect(url) {
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  client.on("error", (e) => fail(`client error: ${e && e.message}`));
  return { ws, client };
}

async function live(url, dir) {
  const { client } = connect(url);
  let info = null, channels = null, closed = false;
  const statuses = [];
  client.on("serverInfo", (i) => (info = i));
  client.on("status", (s) => statuses.push(s));
  client.on("close", () => (closed = true));
  const decoders = new Map();
  client.on("advertise", (list) => {
    channels = list;
    for (const c of list) {
      if (c.encoding !== "cdr" || c.schemaEncoding !== "omgidl") fail(`channel ${c.topic}: ${c.encoding} / ${c.schemaEncoding}`);
      if (c.schema.includes("#include")) fail(`channel ${c.topic}: schema not self-contained`);
      decoders.set(c.id, { topic: c.topic, reader: new MessageReader(c.schemaName, parseIDL(c.schema)) });
      console.log(`judge: channel ${c.id} ${c.topic} ${c.schemaName}`);
    }
  });
  await waitFor(() => info && channels, 20000, "serverInfo and advertise");
  if (info.name !== "nrmc-bridge") fail(`server name ${info.name}`);
  console.log(`judge: connected: ${channels.length} channels, capabilities [${info.capabilities}]`);
  await waitFor(() => fs.existsSync(path.join(dir, "go")), 120000, "the go file");

  const wanted = ["nrmc/control/twist", "nrmc/camera/image", "foxglove/camera/image", "foxglove/features", "foxglove/residual"];
  const bySub = new Map(), received = new Map(), subOf = new Map();
  for (const topic of wanted) {
    const c = channels.find((x) => x.topic === topic);
    if (!c) fail(`no channel ${topic}`);
    const sub = client.subscribe(c.id);
    bySub.set(sub, c.id);
    subOf.set(topic, sub);
    received.set(topic, []);
  }
  const lastTimestamp = new Map();  // per topic: the receive timestamps never go back
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const channel = bySub.get(subscriptionId);
    if (channel === undefined) fail(`a message of subscription ${subscriptionId}, not one of ours`);
    const d = decoders.get(channel);
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    if (bytes[0] !== 0 || bytes[1] !== 1) fail(`${d.topic}: encapsulation ${bytes[0]} ${bytes[1]}, not CDR_LE`);
    if (timestamp <= 0n) fail(`${d.topic}: receive timestamp ${timestamp}`);
    if (timestamp < (lastTimestamp.get(d.topic) || 0n)) fail(`${d.topic}: receive timestamp ${timestamp} went back`);
    lastTimestamp.set(d.topic, timestamp);
    received.get(d.topic).push(bytes);  // decoded at the end: a client that decodes 640 x 480 images as they come is a slow one
  });
  console.log(`judge: subscribed to ${wanted.join(", ")}`);
  const expectedPath = path.join(dir, "expected.jsonl");
  await waitFor(() => fs.existsSync(expectedPath), 600000, "expected.jsonl");
  client.unsubscribe(subOf.get("nrmc/camera/image"));
  client.unsubscribe(subOf.get("foxglove/camera/image"));
  console.log("judge: unsubscribed from the image");
  await sleep(1000);
  client.close();
  await waitFor(() => closed, 10000, "the close");
  const errors = statuses.filter((s) => s.level >= 2);
  if (errors.length) fail(`error status: ${errors[0].message}`);
  const decoded = new Map();
  for (const [topic, list] of received) {
    const reader = [...decoders.values()].find((d) => d.topic === topic).reader;
    decoded.set(topic, list.map((bytes) => compact(reader.readMessage(bytes))));
  }
  compare(decoded, expectedPath);
}

function compare(received, expectedPath) {
  const byFrame = new Map(), byCapture = new Map();
  for (const line of fs.readFileSync(expectedPath, "utf8").split("\n")) {
    if (!line) continue;
    const j = JSON.parse(line);
    if (j.end) continue;
    const v = j.value;
    const frame = v.frame !== undefined ? v.frame : v.state && v.state.frame;
    const k = `${j.topic}#${frame}`;
    if (!byFrame.has(k)) byFrame.set(k, []);
    byFrame.get(k).push(v);
    if (v.stamps) byCapture.set(`${j.topic}@${v.stamps.capture_ns}`, v);
  }
  // A received sample equals a recorded one of its frame. The recorder can miss a
  // sample of a keep-last writer when it lags (docs/record-replay.md); those are
  // counted, and most must have been recorded.
  const compared = new Map(), unrecorded = new Map();
  const matchOne = (topic, frame, value, what) => {
    const candidates = byFrame.get(`${topic}#${frame}`) || [];
    if (!candidates.length) {
      unrecorded.set(topic, (unrecorded.get(topic) || 0) + 1);
      return;
    }
    const r = candidates.map((e) => same(e, value, what));
    if (!r.includes(true)) fail(r[0]);
    compared.set(topic, (compared.get(topic) || 0) + 1);
  };
  const twists = received.get("nrmc/control/twist"), images = received.get("nrmc/camera/image");
  const raws = received.get("foxglove/camera/image"), marks = received.get("foxglove/features");
  const residuals = received.get("foxglove/residual");
  for (const [topic, list] of received) if (list.length < 20) fail(`only ${list.length} messages on ${topic}`);
  let last = -1n;
  twists.forEach((t, k) => {
    if (BigInt(t.frame) < last) fail(`twist #${k}: frame ${t.frame} after ${last}`);
    last = BigInt(t.frame);
    matchOne("nrmc/control/twist", String(t.frame), t, `twist #${k} (frame ${t.frame})`);
  });
  images.forEach((im, k) => {
    if (im.width !== 640 || im.height !== 480) fail(`image #${k}: ${im.width} x ${im.height}`);
    matchOne("nrmc/camera/image", String(im.state.frame), im, `image #${k} (frame ${im.state.frame})`);
  });
  raws.forEach((r, k) => {
    const ns = BigInt(r.timestamp.sec) * 1000000000n + BigInt(r.timestamp.nsec);
    const im = byCapture.get(`nrmc/camera/image@${ns}`);
    if (!im) return unrecorded.set("foxglove/camera/image", (unrecorded.get("foxglove/camera/image") || 0) + 1);
    compared.set("foxglove/camera/image", (compared.get("foxglove/camera/image") || 0) + 1);
    if (r.width !== 640 || r.height !== 480 || r.step !== 640 || r.encoding !== "mono8" || r.data.length !== 640 * 480)
      fail(`RawImage #${k}: ${r.width} x ${r.height} step ${r.step} ${r.encoding}, ${r.data.length} octets`);
    // The image's pixels array is the fixed-size maximum: the first width x height are the image.
    if (im.width * im.height !== im.pixels.length) fail(`RawImage #${k}: the recorded image is not full-size`);
    const s = same(im.pixels, r.data, `RawImage #${k}.data`);
    if (s !== true) fail(s);
  });
  marks.forEach((m, k) => {
    const ns = BigInt(m.points[0].timestamp.sec) * 1000000000n + BigInt(m.points[0].timestamp.nsec);
    const f = byCapture.get(`nrmc/vision/features@${ns}`);
    if (!f) return unrecorded.set("foxglove/features", (unrecorded.get("foxglove/features") || 0) + 1);
    compared.set("foxglove/features", (compared.get("foxglove/features") || 0) + 1);
    const valid = f.points.filter((q) => q.valid), pts = m.points[0].points;
    if (pts.length !== valid.length) fail(`annotations #${k}: ${pts.length} points for ${valid.length} features`);
    for (let i = 0; i < valid.length; ++i)
      if (pts[i].x !== valid[i].u + 0.5 || pts[i].y !== valid[i].v + 0.5) fail(`annotations #${k}: point ${i}`);
  });
  residuals.forEach((r, k) => {
    const g = (byFrame.get(`nrmc/camera/ground_truth#${r.frame}`) || [])[0];
    if (!g) return unrecorded.set("foxglove/residual", (unrecorded.get("foxglove/residual") || 0) + 1);
    compared.set("foxglove/residual", (compared.get("foxglove/residual") || 0) + 1);
    if (r.t !== g.t || r.residual_px !== g.residual_px || r.passive_px !== g.passive_px || r.cancelling !== (g.phase === 2))
      fail(`residual #${k} is not the ground truth of frame ${r.frame}`);
  });
  for (const [topic, list] of received) {
    const n = compared.get(topic) || 0;
    if (n < 20 || n < 0.9 * list.length) fail(`${topic}: ${n} of ${list.length} received messages had a recorded sample to compare with`);
  }
  console.log(`judge: received ${[...received].map(([t, l]) => `${t} ${l.length}`).join(", ")}`);
  console.log(`judge: compared with the recording ${[...compared].map(([t, n]) => `${t} ${n}`).join(", ")}` +
              `; not recorded ${[...unrecorded].map(([t, n]) => `${t} ${n}`).join(", ") || "none"}`);
  console.log(`judge: twist frames ${twists[0].frame}..${twists[twists.length - 1].frame} never go back`);
  console.log(`judge: every twist, image (640 x 480) and residual equals a recorded sample of its frame; ` +
              `every RawImage and feature annotation matches the recorded sample of its capture time`);
}

async function slow(url, seconds, dir) {
  const { ws, client } = connect(url);
  let channels = null;
  client.on("advertise", (list) => (channels = list));
  await waitFor(() => channels, 20000, "advertise");
  console.log("judge: slow client connected");
  // With DIR: subscribe when the live judge does (DIR/go), while images still flow.
  if (dir) await waitFor(() => fs.existsSync(path.join(dir, "go")), 120000, "the go file");
  client.subscribe(channels.find((c) => c.topic === "nrmc/camera/image").id);
  let n = 0;
  client.on("message", () => ++n);
  await waitFor(() => n > 0, 120000, "a first image");
  ws._socket.pause();  // read nothing more: the kernel's buffers fill, then the bridge's queue
  console.log(`judge: slow client paused after ${n} images`);
  await sleep(seconds * 1000);
  ws._socket.destroy();  // gone mid-stream, no close handshake
  console.log(`judge: slow client destroyed its socket (${n} images read)`);
}

// A raw ws connection that collects what the server sends.
async function raw(url, protocols = [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) {
  const ws = new WebSocket(url, protocols);
  const got = { texts: [], binaries: 0, closed: null, error: null, ws };
  ws.on("message", (data, isBinary) => (isBinary ? ++got.binaries : got.texts.push(JSON.parse(String(data)))));
  ws.on("close", (code) => (got.closed = code));
  ws.on("error", (e) => (got.error = e));
  ws.on("unexpected-response", (req, res) => (got.error = new Error(`HTTP ${res.statusCode}`)));
  await waitFor(() => ws.readyState === WebSocket.OPEN || got.error || got.closed !== null, 10000, "the connection");
  return got;
}

async function hostile(url) {
  const c = await raw(url);
  if (c.error) fail(`connect: ${c.error.message}`);
  await waitFor(() => c.texts.length >= 2, 10000, "serverInfo and advertise");
  const nChannels = c.texts[1].channels.length;
  const bad = [
    ["not JSON", "{this is not json"],
    ["a JSON array", "[1, 2, 3]"],
    ["no op", JSON.stringify({ subscriptions: [] })],
    ["a number op", JSON.stringify({ op: 7 })],
    ["an unknown op", JSON.stringify({ op: "explode" })],
    ["client advertise (not offered)", JSON.stringify({ op: "advertise", channels: [{ id: 1, topic: "x", encoding: "cdr", schemaName: "y" }] })],
    ["setParameters (not offered)", JSON.stringify({ op: "setParameters", parameters: [] })],
    ["subscribe without subscriptions", JSON.stringify({ op: "subscribe" })],
    ["subscribe of an unknown channel", JSON.stringify({ op: "subscribe", subscriptions: [{ id: 1, channelId: 9999 }] })],
    ["subscribe with a negative id", JSON.stringify({ op: "subscribe", subscriptions: [{ id: -1, channelId: 1 }] })],
    ["subscribe with a string channel", JSON.stringify({ op: "subscribe", subscriptions: [{ id: 2, channelId: "1" }] })],
    ["subscribe with a huge id", JSON.stringify({ op: "subscribe", subscriptions: [{ id: 2 ** 40, channelId: 1 }] })],
    ["unsubscribe of an unknown id", JSON.stringify({ op: "unsubscribe", subscriptionIds: [424242] })],
    ["unsubscribe without ids", JSON.stringify({ op: "unsubscribe", subscriptionIds: "all" })],
  ];
  for (const [what, text] of bad) {
    const before = c.texts.length;
    c.ws.send(text);
    await waitFor(() => c.texts.length > before, 5000, `a status for ${what}`);
    const s = c.texts[c.texts.length - 1];
    if (s.op !== "status" || s.level !== 2 || !s.message) fail(`${what}: got ${JSON.stringify(s)}`);
    console.log(`judge: ${what}: status "${s.message}"`);
  }
  for (const [what, bytes] of [["binary client data", Uint8Array.from([1, 5, 0, 0, 0, 42])], ["an empty binary", new Uint8Array(0)]]) {
    const before = c.texts.length;
    c.ws.send(bytes);
    await waitFor(() => c.texts.length > before, 5000, `a status for ${what}`);
    console.log(`judge: ${what}: status "${c.texts[c.texts.length - 1].message}"`);
  }
  // The same subscription twice, then the good ones work on the same connection.
  const before = c.texts.length;
  c.ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 5, channelId: 1 }, { id: 6, channelId: 1 }] }));
  await waitFor(() => c.texts.length > before, 5000, "a status for a second subscription to one channel");
  console.log(`judge: a second subscription to channel 1: status "${c.texts[c.texts.length - 1].message}"`);
  const n = c.texts.length;
  c.ws.send(JSON.stringify({ op: "unsubscribe", subscriptionIds: [5] }));
  await sleep(300);
  if (c.texts.length !== n) fail(`a good unsubscribe got ${JSON.stringify(c.texts[n])}`);
  if (c.closed !== null) fail(`the connection closed (${c.closed})`);

  // Without the subprotocol: refused.
  const p = await raw(url, ["not.foxglove"]);
  if (!p.error) fail("a handshake without foxglove.websocket.v1 was accepted");
  console.log(`judge: a handshake without the subprotocol: refused (${p.error.message})`);
  // Oversized: only that connection closes (1009).
  const big = await raw(url);
  big.ws.send("x".repeat(2 << 20));
  await waitFor(() => big.closed !== null, 10000, "the oversized message's close");
  console.log(`judge: a 2 MiB message: that connection closed with ${big.closed}`);
  if (c.closed !== null) fail("the first connection closed too");
  // At most 32 clients at once (c is one): the 33rd is refused, and one more is served once one left.
  const many = [];
  for (let i = 0; i < 31; ++i) many.push(await raw(url));
  if (many.some((x) => x.error)) fail(`client ${many.findIndex((x) => x.error) + 2} of 32 refused`);
  const extra = await raw(url);
  if (!extra.error) fail("a 33rd client was accepted");
  console.log(`judge: 32 clients at once served, the 33rd refused (${extra.error.message})`);
  for (const x of many) x.ws.close();
  await waitFor(() => many.every((x) => x.closed !== null), 10000, "31 closes");
  // A new client is served.
  const fresh = await raw(url);
  await waitFor(() => fresh.texts.length >= 2, 10000, "a new client's advertise");
  if (fresh.texts[1].channels.length !== nChannels) fail("a new client sees other channels");
  console.log(`judge: a new client gets serverInfo and ${nChannels} channels; the bridge survived`);
  for (const x of [c, fresh]) x.ws.close();
  await waitFor(() => c.closed !== null && fresh.closed !== null, 10000, "the closes");
}

// Stays connected until the bridge closes the connection; prints its close code and reason.
async function wait(url) {
  const c = await raw(url);
  if (c.error) fail(`connect: ${c.error.message}`);
  c.ws.on("close", (code, reason) => console.log(`judge: closed by the bridge: ${code} ${reason}`));
  console.log("judge: waiting");
  await waitFor(() => c.closed !== null, 60000, "the bridge to close the connection");
}

const [mode, url, arg] = process.argv.slice(2);
const run = {
  live: () => live(url, arg),
  slow: () => slow(url, Number(arg), process.argv[5]),
  hostile: () => hostile(url),
  wait: () => wait(url),
}[mode];
if (!run || !url) fail("usage: node ws_judge.js live URL DIR | slow URL SECONDS | hostile URL | wait URL");
run().then(() => process.exit(0), (e) => fail(e.stack || String(e)));
