#!/usr/bin/env node
// Read one MCAP file record by record with the official TypeScript stream reader
// (@mcap/core McapStreamReader, chunk CRCs checked) and print every message it yields, one
// JSON line each: {"topic", "log_time" (nanoseconds, as a string), "data"} with the data
// as UTF-8 text for JSON channels, the message decoded by protobufjs from the file's schema
// for the protobuf per-step topics (its fields as JSON; NaN and infinities print as null),
// and null for the others (/scene). The last
// line is {"complete": true|false}: false when the file ended before its footer and closing
// magic (a truncated file: every complete record before the cut was printed).
//
// Usage: node dump.mjs FILE.mcap   (run `npm ci` in this folder first)
// Exit status: 0 if the file read (complete or cut short), 1 on a read error such as a CRC
// mismatch (the message on stderr), 2 on bad usage.

import { open } from "node:fs/promises";

import { McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";

const READ_SIZE = 1 << 20;

async function main(argv) {
  if (argv.length !== 1) {
    process.stderr.write("usage: node dump.mjs FILE.mcap\n");
    return 2;
  }
  const decompressHandlers = await loadDecompressHandlers();
  const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  const channels = new Map();
  const schemas = new Map();
  const types = new Map(); // channel id -> protobufjs Type
  const decoder = new TextDecoder("utf-8", { fatal: true });
  const handle = await open(argv[0], "r");
  const lines = [];
  let footer = false;
  try {
    const buffer = new Uint8Array(READ_SIZE);
    for (;;) {
      const { bytesRead } = await handle.read(buffer, 0, buffer.byteLength, null);
      if (bytesRead === 0) {
        break;
      }
      reader.append(buffer.subarray(0, bytesRead));
      for (let record; (record = reader.nextRecord()); ) {
        if (record.type === "Schema") {
          schemas.set(record.id, record);
        } else if (record.type === "Channel") {
          channels.set(record.id, record);
          const schema = schemas.get(record.schemaId);
          if (record.messageEncoding === "protobuf" && record.topic !== "/scene" && schema) {
            const set = descriptor.FileDescriptorSet.decode(schema.data);
            types.set(record.id, protobuf.Root.fromDescriptor(set).lookupType(schema.name));
          }
        } else if (record.type === "Message") {
          const channel = channels.get(record.channelId);
          if (channel == undefined) {
            throw new Error(`message on channel ${record.channelId} before its channel record`);
          }
          const type = types.get(record.channelId);
          const data =
            channel.messageEncoding === "json"
              ? decoder.decode(record.data)
              : type
                ? type.toObject(type.decode(record.data), { longs: String })
                : null;
          lines.push(
            JSON.stringify({ topic: channel.topic, log_time: String(record.logTime), data }),
          );
        } else if (record.type === "Footer") {
          footer = true;
        }
      }
      if (reader.done()) {
        break;
      }
    }
  } finally {
    await handle.close();
  }
  lines.push(JSON.stringify({ complete: footer && reader.done() }));
  process.stdout.write(`${lines.join("\n")}\n`);
  return 0;
}

main(process.argv.slice(2)).then(
  (code) => {
    process.exitCode = code;
  },
  (error) => {
    process.stderr.write(`dump.mjs: ${error instanceof Error ? error.message : String(error)}\n`);
    process.exitCode = 1;
  },
);
