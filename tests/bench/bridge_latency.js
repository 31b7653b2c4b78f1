// nrmc-bridge's added latency (deploy/bench-bridge.sh): a Foxglove client
// (@foxglove/ws-protocol over ws) subscribes to the twist (and, with --image, the
// image too) for SECONDS and prints, per twist, servo -> bridge (the Message Data
// receive time minus the twist's stamps.servo_out_ns: the DDS hop to the bridge's
// listener) and bridge -> client (this process's wall clock at the message minus
// that receive time: the bridge's queue, the socket, ws and the client's parsing).
//   node bridge_latency.js URL SECONDS [--image]
"use strict";
const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parseIDL } = require("@foxglove/omgidl-parser");
const { MessageReader } = require("@foxglove/omgidl-serialization");
const [url, seconds, image] = process.argv.slice(2);
const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const nowNs = () => BigInt(Math.round((performance.timeOrigin + performance.now()) * 1e6));
let twistSub = -1, twistReader = null, images = 0, imageBytes = 0;
const toBridge = [], toClient = [];
client.on("advertise", (channels) => {
  const twist = channels.find((c) => c.topic === "nrmc/control/twist");
  twistReader = new MessageReader(twist.schemaName, parseIDL(twist.schema));
  twistSub = client.subscribe(twist.id);
  if (image === "--image") client.subscribe(channels.find((c) => c.topic === "nrmc/camera/image").id);
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const at = nowNs();
  if (subscriptionId !== twistSub) {
    ++images;
    imageBytes += data.byteLength;
    return;
  }
  const t = twistReader.readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  if (t.stamps.servo_out_ns <= 0n) return;
  toBridge.push(Number(timestamp - t.stamps.servo_out_ns) / 1e6);
  toClient.push(Number(at - timestamp) / 1e6);
});
const pct = (a, p) => a.slice().sort((x, y) => x - y)[Math.min(a.length - 1, Math.floor(a.length * p))].toFixed(3);
setTimeout(() => {
  if (!toBridge.length) {
    console.log("bridge-latency: no twist received");
    process.exit(1);
  }
  console.log(`bridge-latency${image === "--image" ? " (with the image)" : ""}: ${toBridge.length} twists, ` +
              `servo -> bridge p50 ${pct(toBridge, 0.5)} p99 ${pct(toBridge, 0.99)} ms, ` +
              `bridge -> client p50 ${pct(toClient, 0.5)} p99 ${pct(toClient, 0.99)} ms; ` +
              `${images} images (${(imageBytes / 1e6).toFixed(0)} MB)`);
  process.exit(0);
}, Number(seconds) * 1000);
