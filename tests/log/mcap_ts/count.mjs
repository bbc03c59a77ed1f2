#!/usr/bin/env node
// Read one MCAP file with the official TypeScript implementation (@mcap/core),
// independently of bas_acc's Python reader, and print what it saw as one JSON object:
//
//   {"indexed": {topic: count}, "stream": {topic: count}, "metadata": [names],
//    "attachments": [names], "schemas": {topic: schemaName or messageEncoding}, ...}
//
// "indexed" comes from McapIndexedReader (seeks to the footer, validates the summary CRC,
// then reads every message through the chunk and message indexes, chunk CRCs checked);
// "stream" from McapStreamReader (every record in file order, CRCs checked, must end
// with a footer and the closing magic). metadata, attachments and schemas are read through
// the summary's indexes; "stream_records" has the same as the stream reader met them, and
// "statistics" the Statistics record's per-topic message counts.
//
// Usage: node count.mjs FILE.mcap   (run `npm ci` in this folder first)
// Exit status: 0 if both readers read the whole file, 1 on any read error (the message
// on stderr names the reader), 2 on bad usage.

import { open } from "node:fs/promises";

import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";

const STREAM_READ_SIZE = 1 << 20;

function add(counts, topic) {
  counts[topic] = (counts[topic] ?? 0) + 1;
}

function schemaLabel(channel, schemasById) {
  if (channel.schemaId === 0) {
    return channel.messageEncoding;
  }
  const schema = schemasById.get(channel.schemaId);
  if (schema == undefined) {
    throw new Error(`channel ${channel.id} (${channel.topic}) has unknown schema id ${channel.schemaId}`);
  }
  return schema.name || schema.encoding;
}

function sortedObject(obj) {
  return Object.fromEntries(Object.entries(obj).sort(([a], [b]) => (a < b ? -1 : a > b ? 1 : 0)));
}

async function readIndexed(path, decompressHandlers) {
  const handle = await open(path, "r");
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: new FileHandleReadable(handle),
      decompressHandlers,
    });
    const counts = {};
    for (const channel of reader.channelsById.values()) {
      counts[channel.topic] ??= 0;
    }
    for await (const message of reader.readMessages({ validateCrcs: true })) {
      const channel = reader.channelsById.get(message.channelId);
      if (channel == undefined) {
        throw new Error(`message on channel ${message.channelId}, which the summary does not list`);
      }
      add(counts, channel.topic);
    }
    const metadata = [];
    for await (const record of reader.readMetadata()) {
      metadata.push(record.name);
    }
    const attachments = [];
    for await (const record of reader.readAttachments({ validateCrcs: true })) {
      attachments.push(record.name);
    }
    const schemas = {};
    const statistics = {};
    for (const channel of reader.channelsById.values()) {
      schemas[channel.topic] = schemaLabel(channel, reader.schemasById);
      if (reader.statistics != undefined) {
        const n = reader.statistics.channelMessageCounts.get(channel.id) ?? 0n;
        statistics[channel.topic] = (statistics[channel.topic] ?? 0) + Number(n);
      }
    }
    const compression = [...new Set(reader.chunkIndexes.map((c) => c.compression))].sort();
    return {
      counts,
      metadata,
      attachments,
      schemas,
      statistics: reader.statistics == undefined ? null : statistics,
      totalMessages: reader.statistics == undefined ? null : Number(reader.statistics.messageCount),
      chunks: reader.chunkIndexes.length,
      compression,
      header: { profile: reader.header.profile, library: reader.header.library },
    };
  } finally {
    await handle.close();
  }
}

async function readStream(path, decompressHandlers) {
  const handle = await open(path, "r");
  try {
    const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
    const channels = new Map();
    const schemasById = new Map();
    const counts = {};
    const metadata = [];
    const attachments = [];
    let footer = false;
    const buffer = new Uint8Array(STREAM_READ_SIZE);
    for (;;) {
      const { bytesRead } = await handle.read(buffer, 0, buffer.byteLength, null);
      if (bytesRead === 0) {
        break;
      }
      reader.append(buffer.subarray(0, bytesRead));
      for (let record; (record = reader.nextRecord()); ) {
        switch (record.type) {
          case "Schema":
            schemasById.set(record.id, record);
            break;
          case "Channel":
            channels.set(record.id, record);
            counts[record.topic] ??= 0;
            break;
          case "Message":
            add(counts, channels.get(record.channelId).topic);
            break;
          case "Metadata":
            metadata.push(record.name);
            break;
          case "Attachment":
            attachments.push(record.name);
            break;
          case "Footer":
            footer = true;
            break;
          default:
            break;
        }
      }
      if (reader.done()) {
        break;
      }
    }
    if (!reader.done() || !footer) {
      throw new Error(
        `file ends before its footer and closing magic (${reader.bytesRemaining()} bytes of an incomplete record left)`,
      );
    }
    const schemas = {};
    for (const channel of channels.values()) {
      schemas[channel.topic] = schemaLabel(channel, schemasById);
    }
    return { counts, metadata, attachments, schemas };
  } finally {
    await handle.close();
  }
}

async function main(argv) {
  if (argv.length !== 1) {
    process.stderr.write("usage: node count.mjs FILE.mcap\n");
    return 2;
  }
  const [path] = argv;
  const decompressHandlers = await loadDecompressHandlers();
  const errors = [];
  let indexed;
  let stream;
  try {
    indexed = await readIndexed(path, decompressHandlers);
  } catch (error) {
    errors.push(`McapIndexedReader: ${error instanceof Error ? error.message : String(error)}`);
  }
  try {
    stream = await readStream(path, decompressHandlers);
  } catch (error) {
    errors.push(`McapStreamReader: ${error instanceof Error ? error.message : String(error)}`);
  }
  if (errors.length > 0) {
    process.stderr.write(`count.mjs: ${path}: ${errors.join("; ")}\n`);
    return 1;
  }
  const out = {
    indexed: sortedObject(indexed.counts),
    stream: sortedObject(stream.counts),
    metadata: indexed.metadata,
    attachments: indexed.attachments,
    schemas: sortedObject(indexed.schemas),
    statistics: indexed.statistics == undefined ? null : sortedObject(indexed.statistics),
    total_messages: indexed.totalMessages,
    chunks: indexed.chunks,
    compression: indexed.compression,
    header: indexed.header,
    stream_records: {
      metadata: stream.metadata,
      attachments: stream.attachments,
      schemas: sortedObject(stream.schemas),
    },
  };
  process.stdout.write(`${JSON.stringify(out)}\n`);
  return 0;
}

main(process.argv.slice(2)).then(
  (code) => {
    process.exitCode = code;
  },
  (error) => {
    process.stderr.write(`count.mjs: ${error instanceof Error ? error.stack : String(error)}\n`);
    process.exitCode = 1;
  },
);
