// The live view as the npm @foxglove/ws-protocol FoxgloveClient (0.8.0) reads
// it:
//
//   node client.cjs [--protocol P]... ws://HOST:PORT TOPIC...
//
// connects offering the subprotocols P (default: the client's own,
// foxglove.websocket.v1, as Lichtblick offers; --protocol foxglove.sdk.v1 as
// the Foxglove app does), waits for serverInfo and the advertise of each
// TOPIC, subscribes to each, and prints the first message it decodes on each
// as one JSON line on stdout (in the order they came), then exits 0. Anything
// else (a close, an error, 30 s without all of them) exits 1 saying why on
// stderr. The WebSocket is the npm `ws` package (as in Foxglove's own
// ws-protocol examples), so it runs on any Node from 18 on, Debian 12's
// included.
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const args = process.argv.slice(2);
const protocols = [];
const positional = [];
for (let i = 0; i < args.length; i++) {
  if (args[i] === "--protocol") protocols.push(args[++i]);
  else positional.push(args[i]);
}
const [url, ...topics] = positional;
if (!url || topics.length === 0) {
  console.error("usage: node client.cjs [--protocol P]... ws://HOST:PORT TOPIC...");
  process.exit(2);
}
const fail = (why) => {
  console.error(`npm client: ${why}`);
  process.exit(1);
};
setTimeout(() => fail(`not a message on each of ${topics.join(", ")} within 30 s`), 30000).unref();

const ws = new WebSocket(url, protocols.length > 0 ? protocols : [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
let serverInfo = null;
// Subscription id → channel, for the topics asked for.
const subscriptions = new Map();
const got = new Set();
let done = false;
client.on("error", (e) => fail(`error: ${e && e.message}`));
client.on("close", (e) => (done ? process.exit(0) : fail(`closed: ${e && e.code} ${e && e.reason}`)));
client.on("serverInfo", (info) => {
  serverInfo = info;
});
client.on("advertise", (channels) => {
  for (const channel of channels) {
    const wanted = topics.includes(channel.topic);
    const subscribed = [...subscriptions.values()].some((c) => c.topic === channel.topic);
    if (wanted && !subscribed) {
      subscriptions.set(client.subscribe(channel.id), channel);
    }
  }
});
client.on("message", (m) => {
  const channel = subscriptions.get(m.subscriptionId);
  if (!channel) {
    fail(`message for subscription ${m.subscriptionId}, which was never made`);
  }
  if (got.has(channel.topic)) return;
  got.add(channel.topic);
  const payload = Buffer.from(m.data.buffer, m.data.byteOffset, m.data.byteLength);
  const line = {
    protocol: ws.protocol,
    serverName: serverInfo && serverInfo.name,
    channel,
    subscriptionId: m.subscriptionId,
    timestamp: m.timestamp.toString(),
    payloadHex: payload.toString("hex"),
  };
  const last = got.size === topics.length;
  if (last) done = true;
  process.stdout.write(JSON.stringify(line) + "\n", () => {
    if (last) {
      client.close();
      setTimeout(() => process.exit(0), 1000).unref();
    }
  });
});
