// A goal from the viewer, as Foxglove's and Lichtblick's 3D panel "Publish
// pose" tool sends it, with the npm @foxglove/ws-protocol FoxgloveClient
// (0.8.0): advertise a client channel (encoding cdr, schemaName
// geometry_msgs/PoseStamped, no schema: what the panel advertises), write a
// geometry_msgs/PoseStamped with the ROS 2 definitions the panel publishes
// with (@foxglove/rosmsg-msgs-common's ros2galactic, PublishRos2Datatypes)
// through @foxglove/rosmsg2-serialization's MessageWriter (the players'
// CDR writer), and send it with sendMessage.
//
//   node publish_goal.cjs [--protocol P]... [--schema NAME] [--until TEXT]
//                         [--wait S] URL TOPIC FRAME X Y YAW
//
// It advertises and publishes whatever the server's serverInfo says (a test
// of a refusal needs the request sent), then collects the server's status
// messages until one contains TEXT (default: none; waits S s, default 10)
// and prints one JSON line: the negotiated protocol, serverInfo's
// capabilities, supportedEncodings and metadata, the payload sent (hex) and
// the statuses. Exits 0 once printed; 1 on a close or error first, or when
// nothing connects within 30 s.
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { MessageWriter } = require("@foxglove/rosmsg2-serialization");
const { ros2galactic } = require("@foxglove/rosmsg-msgs-common");
const WebSocket = require("ws");

const args = process.argv.slice(2);
const protocols = [];
let schemaName = "geometry_msgs/PoseStamped";
let until = null;
let waitS = 10;
const positional = [];
for (let i = 0; i < args.length; i++) {
  if (args[i] === "--protocol") protocols.push(args[++i]);
  else if (args[i] === "--schema") schemaName = args[++i];
  else if (args[i] === "--until") until = args[++i];
  else if (args[i] === "--wait") waitS = Number(args[++i]);
  else positional.push(args[i]);
}
const [url, topic, frame, xs, ys, yaws] = positional;
if (!yaws) {
  console.error("usage: node publish_goal.cjs [--protocol P]... [--schema NAME] [--until TEXT] [--wait S] URL TOPIC FRAME X Y YAW");
  process.exit(2);
}
const fail = (why) => {
  console.error(`npm publish client: ${why}`);
  process.exit(1);
};
const connectTimer = setTimeout(() => fail("no serverInfo within 30 s"), 30000);
connectTimer.unref();

// The definitions the 3D panel publishes with, root first (as Foxglove's
// rosDatatypesToMessageDefinition orders them).
function definitions(root) {
  const out = [];
  const seen = new Set();
  const queue = [root];
  while (queue.length > 0) {
    const name = queue.shift();
    if (seen.has(name)) continue;
    seen.add(name);
    const def = ros2galactic[name];
    if (!def) fail(`no ROS 2 definition of ${name}`);
    out.push({ name, definitions: def.definitions });
    for (const field of def.definitions) {
      if (field.isComplex) queue.push(field.type);
    }
  }
  return out;
}

const x = Number(xs);
const y = Number(ys);
const yaw = Number(yaws);
const nowMs = Date.now();
const message = {
  header: {
    stamp: { sec: Math.floor(nowMs / 1000), nanosec: (nowMs % 1000) * 1e6 },
    frame_id: frame,
  },
  pose: {
    position: { x, y, z: 0 },
    orientation: { x: 0, y: 0, z: Math.sin(yaw / 2), w: Math.cos(yaw / 2) },
  },
};
const payload = new MessageWriter(definitions("geometry_msgs/PoseStamped")).writeMessage(message);

const ws = new WebSocket(url, protocols.length > 0 ? protocols : [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const statuses = [];
let info = null;
let printed = false;
const print = () => {
  if (printed) return;
  printed = true;
  const line = {
    protocol: ws.protocol,
    capabilities: info && info.capabilities,
    supportedEncodings: info && info.supportedEncodings,
    metadata: info && info.metadata,
    payloadHex: Buffer.from(payload.buffer, payload.byteOffset, payload.byteLength).toString("hex"),
    statuses,
  };
  process.stdout.write(JSON.stringify(line) + "\n", () => {
    client.close();
    setTimeout(() => process.exit(0), 1000).unref();
  });
};
client.on("error", (e) => fail(`error: ${e && e.message}`));
client.on("close", (e) => (printed ? process.exit(0) : fail(`closed: ${e && e.code} ${e && e.reason}`)));
client.on("status", (s) => {
  statuses.push({ level: s.level, message: s.message });
  if (until !== null && String(s.message).includes(until)) print();
});
client.on("serverInfo", (i) => {
  info = i;
  clearTimeout(connectTimer);
  const channelId = client.advertise({ topic, encoding: "cdr", schemaName });
  client.sendMessage(channelId, payload);
  setTimeout(print, waitS * 1000).unref();
});
