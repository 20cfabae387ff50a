// Reads an MCAP file as Foxglove does and prints what it decodes, as one JSON document:
//   node decode_bag.mjs FILE.mcap [TOPIC ...]
// The file is opened with @mcap/core's indexed reader (its summary and chunk indexes, the way
// Foxglove opens a local file), chunks decompressed with @mcap/support's handlers (zstd, lz4);
// each channel's schema is parsed with @foxglove/rosmsg (ROS 2 .msg text with its dependencies,
// the `ros2msg` encoding) and every message of the given topics (all topics when none is
// given) decoded from CDR with @foxglove/rosmsg2-serialization's MessageReader. Output:
//   {"channels": [{topic, schemaName, schemaEncoding, messageEncoding, metadata, datatypes}],
//    "messages": [{topic, logTime, publishTime, trailingBytes, message}]}
// with times in ns as strings, typed arrays as plain arrays, bigints as strings. Exit code 2,
// with the reason on stderr, when the file cannot be read or a schema or message cannot be
// decoded.
import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

class FileReadable {
  constructor(handle) {
    this.handle = handle;
  }
  async size() {
    return BigInt((await this.handle.stat()).size);
  }
  async read(offset, size) {
    const buffer = new Uint8Array(Number(size));
    const { bytesRead } = await this.handle.read(buffer, 0, buffer.length, Number(offset));
    if (bytesRead !== buffer.length) {
      throw new Error(`short read: ${bytesRead} of ${buffer.length} bytes at ${offset}`);
    }
    return buffer;
  }
}

function plain(_key, value) {
  if (typeof value === "bigint") return value.toString();
  if (ArrayBuffer.isView(value)) return Array.from(value, (x) => (typeof x === "bigint" ? x.toString() : x));
  return value;
}

async function main() {
  const [path, ...topics] = process.argv.slice(2);
  if (!path) throw new Error("usage: node decode_bag.mjs FILE.mcap [TOPIC ...]");
  const handle = await open(path, "r");
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: new FileReadable(handle),
      decompressHandlers: await loadDecompressHandlers(),
    });
    const channels = [];
    const readers = new Map();
    for (const channel of reader.channelsById.values()) {
      const schema = reader.schemasById.get(channel.schemaId);
      if (!schema) throw new Error(`channel ${channel.topic}: no schema ${channel.schemaId}`);
      if (schema.encoding !== "ros2msg" || channel.messageEncoding !== "cdr") {
        throw new Error(`channel ${channel.topic}: ${schema.encoding}/${channel.messageEncoding}, not ros2msg/cdr`);
      }
      const definitions = parse(new TextDecoder().decode(schema.data), { ros2: true });
      readers.set(channel.id, new MessageReader(definitions));
      channels.push({
        topic: channel.topic,
        schemaName: schema.name,
        schemaEncoding: schema.encoding,
        messageEncoding: channel.messageEncoding,
        metadata: Object.fromEntries(channel.metadata),
        datatypes: definitions.map((d) => d.name ?? ""),
      });
    }
    const messages = [];
    for await (const message of reader.readMessages(topics.length ? { topics } : {})) {
      const messageReader = readers.get(message.channelId);
      const decoded = messageReader.readMessage(message.data);
      messages.push({
        topic: reader.channelsById.get(message.channelId).topic,
        logTime: message.logTime,
        publishTime: message.publishTime,
        trailingBytes: messageReader.lastReadHadTrailingBytes(),
        message: decoded,
      });
    }
    process.stdout.write(JSON.stringify({ channels, messages }, plain) + "\n");
  } finally {
    await handle.close();
  }
}

main().catch((error) => {
  process.stderr.write(`decode_bag: ${error.stack ?? error}\n`);
  process.exit(2);
});
