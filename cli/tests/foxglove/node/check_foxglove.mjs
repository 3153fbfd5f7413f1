// Reads a run's MCAP file with Foxglove's reader (@mcap/core) and decodes its foxglove.*
// channels with protobuf types generated from Foxglove's own schema definitions
// (@foxglove/schemas, not the descriptors the file carries); /truth and /event are decoded with
// their stored FileDescriptorSet, as Foxglove does for any protobuf channel. Prints what
// cli/tests/foxglove.rs asserts, as JSON.

import { open } from "node:fs/promises";

import { foxgloveEnumSchemas, foxgloveMessageSchemas, generateProto } from "@foxglove/schemas/internal.js";
import { McapIndexedReader } from "@mcap/core";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";

const FOXGLOVE = { "/tf": "FrameTransforms", "/scene": "SceneUpdate", "/pose": "PosesInFrame", "/log": "Log" };

/** Every Foxglove message type, parsed from the .proto text @foxglove/schemas generates. */
function foxgloveRoot() {
  const root = new protobuf.Root();
  root.addJSON(protobuf.common["google/protobuf/timestamp.proto"].nested);
  root.addJSON(protobuf.common["google/protobuf/duration.proto"].nested);
  for (const schema of Object.values(foxgloveMessageSchemas)) {
    const enums = Object.values(foxgloveEnumSchemas).filter((e) => e.parentSchemaName === schema.name);
    protobuf.parse(generateProto(schema, enums), root, { keepCase: true });
  }
  root.resolveAll();
  return root;
}

/** The type `name` of a channel's stored FileDescriptorSet. */
function storedType(schema) {
  const set = descriptor.FileDescriptorSet.decode(schema.data);
  return protobuf.Root.fromDescriptor(set).lookupType(schema.name);
}

const handle = await open(process.argv[2], "r");
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, length) => {
    const buffer = new Uint8Array(Number(length));
    await handle.read(buffer, 0, Number(length), Number(offset));
    return buffer;
  },
};
const reader = await McapIndexedReader.Initialize({ readable });
const root = foxgloveRoot();
const types = new Map();
const schemas = {};
for (const channel of reader.channelsById.values()) {
  const schema = reader.schemasById.get(channel.schemaId);
  schemas[channel.topic] = schema.name;
  const name = FOXGLOVE[channel.topic];
  if (name !== undefined) {
    if (schema.name !== `foxglove.${name}`) throw new Error(`${channel.topic}: schema ${schema.name}`);
    types.set(channel.id, root.lookupType(`foxglove.${name}`));
  } else if (channel.topic === "/truth" || channel.topic === "/event") {
    types.set(channel.id, storedType(schema));
  }
}

const counts = {};
const truth = new Map();
const frames = new Set();
const ball = [];
const logs = [];
let events = 0;
const sceneIds = new Set();
for await (const message of reader.readMessages()) {
  const topic = reader.channelsById.get(message.channelId).topic;
  counts[topic] = (counts[topic] ?? 0) + 1;
  const type = types.get(message.channelId);
  if (type === undefined) continue;
  const decoded = type.toObject(type.decode(message.data), { longs: String, enums: String, defaults: true });
  const time = message.logTime.toString();
  if (topic === "/truth") truth.set(time, decoded.q);
  else if (topic === "/event") events += 1;
  else if (topic === "/tf") {
    for (const t of decoded.transforms) {
      frames.add(`${t.parent_frame_id} -> ${t.child_frame_id}`);
      if (t.child_frame_id === "ball") ball.push({ time, x: t.translation.x, y: t.translation.y });
    }
  } else if (topic === "/scene") decoded.entities.forEach((e) => sceneIds.add(e.id));
  else if (topic === "/log") logs.push({ level: decoded.level, message: decoded.message });
}
await handle.close();

// The world -> ball translation against /truth's x, y at the same log time.
const offsets = ball.map((b) => Math.hypot(b.x - truth.get(b.time)[0], b.y - truth.get(b.time)[1]));
console.log(JSON.stringify({
  schemas,
  counts,
  frames: [...frames].sort(),
  ball_transforms: ball.length,
  max_ball_offset: Math.max(...offsets),
  ball_travel: Math.max(...ball.map((b) => Math.hypot(b.x - ball[0].x, b.y - ball[0].y))),
  scene_ids: [...sceneIds].sort(),
  events,
  logs,
}));
