// The live view as the npm @foxglove/ws-protocol FoxgloveClient (0.8.0) reads
// it: node client.cjs ws://HOST:PORT TOPIC connects offering the client's one
// subprotocol (foxglove.websocket.v1), waits for serverInfo and the advertise
// of TOPIC, subscribes, and prints the first message it decodes as one JSON
// line on stdout, then exits 0. Anything else (a close, an error, 30 s without
// a message) exits 1 saying why on stderr. The WebSocket is the npm `ws`
// package (as in Foxglove's own ws-protocol examples), so it runs on any Node
// from 18 on, Debian 12's included.
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const [url, topic] = process.argv.slice(2);
if (!url || !topic) {
  console.error("usage: node client.cjs ws://HOST:PORT TOPIC");
  process.exit(2);
}
const fail = (why) => {
  console.error(`npm client: ${why}`);
  process.exit(1);
};
setTimeout(() => fail("no message within 30 s"), 30000).unref();

const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
let serverInfo = null;
let channel = null;
let subscription = null;
let done = false;
client.on("error", (e) => fail(`error: ${e && e.message}`));
client.on("close", (e) => (done ? process.exit(0) : fail(`closed: ${e && e.code} ${e && e.reason}`)));
client.on("serverInfo", (info) => {
  serverInfo = info;
});
client.on("advertise", (channels) => {
  const found = channels.find((c) => c.topic === topic);
  if (found && subscription === null) {
    channel = found;
    subscription = client.subscribe(found.id);
  }
});
client.on("message", (m) => {
  if (m.subscriptionId !== subscription) {
    fail(`message for subscription ${m.subscriptionId}, not ${subscription}`);
  }
  const payload = Buffer.from(m.data.buffer, m.data.byteOffset, m.data.byteLength);
  const line = {
    protocol: ws.protocol,
    serverName: serverInfo && serverInfo.name,
    channel,
    subscriptionId: m.subscriptionId,
    timestamp: m.timestamp.toString(),
    payloadHex: payload.toString("hex"),
  };
  done = true;
  process.stdout.write(JSON.stringify(line) + "\n", () => {
    client.close();
    setTimeout(() => process.exit(0), 1000).unref();
  });
});
