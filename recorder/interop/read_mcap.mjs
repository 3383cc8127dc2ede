// Reads an MCAP file with the field's own readers and prints what they see as JSON.
//
//   node read_mcap.mjs [--reader auto|indexed|stream] FILE
//
// Readers: @mcap/core's McapIndexedReader (Footer -> summary -> ChunkIndex ->
// MessageIndex, random access through a file handle) or McapStreamReader
// (record by record from the magic on, as a killed recorder's file must be
// read). `auto` (the default) takes the indexed reader and falls back to the
// stream reader when the file has no readable summary (a truncated file),
// reporting why in "indexed_error".
//
// Every message is decoded with @foxglove/omgidl-serialization's MessageReader
// built from the schema embedded in the file (encoding "omgidl", the IDL
// text parsed by @foxglove/omgidl-parser; root type = the schema name, e.g.
// "qcar::msg::Measurement"). Zstd chunks are decompressed with fzstd.
//
// Strict on purpose: a channel that is not cdr/omgidl, a schema that does not
// parse, a message that does not decode, a CRC mismatch - anything the
// readers reject - exits with status 1 and the reason on stderr, so the C++
// test that runs this script fails instead of comparing a partial picture.
//
// Output (stdout, one JSON object): header, reader used, completeness, chunk
// count, statistics (indexed), and per channel: id, topic, encodings,
// metadata, schema name, message_count and every message (sequence, times,
// decoded fields). 64-bit integers (BigInt) are printed as exact JSON
// integers, doubles in JavaScript's shortest round-trip form (-0 as -0.0), non-finite
// doubles as the strings "NaN", "Infinity", "-Infinity", octet sequences as
// arrays of numbers.
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import { decompress as zstdDecompress } from "fzstd";
import { open, readFile } from "node:fs/promises";
import process from "node:process";

const decompressHandlers = {
  zstd: (buffer, decompressedSize) => {
    const out = zstdDecompress(buffer, new Uint8Array(Number(decompressedSize)));
    if (out.byteLength !== Number(decompressedSize)) {
      throw new Error(`zstd chunk decompressed to ${out.byteLength} bytes, chunk header says ${decompressedSize}`);
    }
    return out;
  },
};

/** JSON text of `v` with BigInt as exact integers (JSON.stringify refuses BigInt). */
function toJson(v) {
  switch (typeof v) {
    case "bigint":
      return v.toString();
    case "number":
      if (Object.is(v, -0)) return "-0.0";  // JSON.stringify(-0) is "0": the sign would be lost
      return Number.isFinite(v) ? JSON.stringify(v) : JSON.stringify(String(v));
    case "string":
    case "boolean":
      return JSON.stringify(v);
    case "undefined":
      return "null";
    case "object": {
      if (v === null) return "null";
      if (ArrayBuffer.isView(v) || Array.isArray(v)) return "[" + Array.from(v, toJson).join(",") + "]";
      if (v instanceof Map) return toJson(Object.fromEntries(v));
      return "{" + Object.entries(v).map(([k, x]) => JSON.stringify(k) + ":" + toJson(x)).join(",") + "}";
    }
    default:
      throw new Error(`cannot print a ${typeof v} as JSON`);
  }
}

/** A file handle as @mcap/core's IReadable (random access, like Foxglove reading a local file). */
async function fileReadable(path) {
  const handle = await open(path, "r");
  const { size } = await handle.stat();
  return {
    handle,
    size: async () => BigInt(size),
    read: async (offset, length) => {
      const buf = new Uint8Array(Number(length));
      const { bytesRead } = await handle.read(buf, 0, buf.byteLength, Number(offset));
      if (bytesRead !== buf.byteLength) {
        throw new Error(`short read at offset ${offset}: ${bytesRead} of ${length} bytes`);
      }
      return buf;
    },
  };
}

/** Collects channels and their decoded messages; decoders are built once per channel. */
class Collector {
  constructor() {
    this.schemas = new Map();
    this.channels = new Map();
  }

  addSchema(s) {
    this.schemas.set(s.id, s);
  }

  addChannel(c) {
    if (this.channels.has(c.id)) return;  // the stream reader already checks repeats are identical
    const schema = this.schemas.get(c.schemaId);
    if (!schema) throw new Error(`channel ${c.id} (${c.topic}): schema ${c.schemaId} not seen before it`);
    if (c.messageEncoding !== "cdr") {
      throw new Error(`channel ${c.id} (${c.topic}): message encoding '${c.messageEncoding}', expected 'cdr'`);
    }
    if (schema.encoding !== "omgidl") {
      throw new Error(`schema ${schema.id} (${schema.name}): encoding '${schema.encoding}', expected 'omgidl'`);
    }
    const idl = new TextDecoder("utf-8", { fatal: true }).decode(schema.data);
    const definitions = parseIDL(idl);
    const root = definitions.find((d) => d.name === schema.name);
    if (!root || root.aggregatedKind !== "struct") {
      throw new Error(`schema ${schema.id}: no struct '${schema.name}' in its IDL ` +
                      `(has ${definitions.map((d) => d.name).join(", ")})`);
    }
    this.channels.set(c.id, {
      id: c.id,
      topic: c.topic,
      message_encoding: c.messageEncoding,
      metadata: Object.fromEntries(c.metadata),
      schema_id: schema.id,
      schema_name: schema.name,
      schema_encoding: schema.encoding,
      reader: new MessageReader(schema.name, definitions),
      messages: [],
    });
  }

  addMessage(m) {
    const c = this.channels.get(m.channelId);
    if (!c) throw new Error(`message on channel ${m.channelId} before its channel record`);
    let decoded;
    try {
      decoded = c.reader.readMessage(m.data);
    } catch (e) {
      throw new Error(`${c.topic}: message #${c.messages.length} (sequence ${m.sequence}, log time ${m.logTime}, ` +
                      `${m.data.byteLength} bytes) does not decode as ${c.schema_name}: ${e.message}`);
    }
    c.messages.push({ sequence: m.sequence, log_time: m.logTime, publish_time: m.publishTime, data: decoded });
  }

  channelsJson() {
    return [...this.channels.values()].map(({ reader, messages, ...rest }) => ({
      ...rest,
      message_count: messages.length,
      messages,
    }));
  }
}

async function readIndexed(path) {
  const readable = await fileReadable(path);
  try {
    const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
    const col = new Collector();
    for (const s of reader.schemasById.values()) col.addSchema(s);
    for (const c of reader.channelsById.values()) col.addChannel(c);
    let n = 0;
    for await (const m of reader.readMessages({ validateCrcs: true })) {
      col.addMessage(m);
      n++;
    }
    const st = reader.statistics;
    return {
      reader: "indexed",
      complete: true,
      header: { profile: reader.header.profile, library: reader.header.library },
      chunks: reader.chunkIndexes.length,
      statistics: st && {
        message_count: st.messageCount,
        schema_count: st.schemaCount,
        channel_count: st.channelCount,
        chunk_count: st.chunkCount,
        metadata_count: st.metadataCount,
        message_start_time: st.messageStartTime,
        message_end_time: st.messageEndTime,
        channel_message_counts: Object.fromEntries(st.channelMessageCounts),
      },
      message_count: n,
      channels: col.channelsJson(),
    };
  } finally {
    await readable.handle.close();
  }
}

async function readStream(path) {
  const bytes = await readFile(path);
  const reader = new McapStreamReader({ includeChunks: true, decompressHandlers, validateCrcs: true });
  reader.append(new Uint8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength));
  const col = new Collector();
  let header;
  let chunks = 0;
  let n = 0;
  let dataEnd = false;
  const metadata = [];
  for (let r; (r = reader.nextRecord()); ) {
    switch (r.type) {
      case "Header": header = { profile: r.profile, library: r.library }; break;
      case "Schema": col.addSchema(r); break;
      case "Channel": col.addChannel(r); break;
      case "Message": col.addMessage(r); n++; break;
      case "Chunk": chunks++; break;
      case "DataEnd": dataEnd = true; break;
      case "Metadata": metadata.push({ name: r.name, metadata: Object.fromEntries(r.metadata) }); break;
      default: break;
    }
  }
  return {
    reader: "stream",
    complete: reader.done(),          // Footer and trailing magic read
    data_end: dataEnd,
    bytes_unparsed: reader.bytesRemaining(),  // the incomplete tail of a truncated file
    header,
    chunks,
    metadata,
    message_count: n,
    channels: col.channelsJson(),
  };
}

async function main(argv) {
  let mode = "auto";
  const files = [];
  for (let i = 0; i < argv.length; i++) {
    if (argv[i] === "--reader") mode = argv[++i];
    else files.push(argv[i]);
  }
  if (files.length !== 1 || !["auto", "indexed", "stream"].includes(mode)) {
    throw new Error("usage: node read_mcap.mjs [--reader auto|indexed|stream] FILE.mcap");
  }
  const [path] = files;
  const size = (await readFile(path)).byteLength;
  let out;
  if (mode === "stream") {
    out = await readStream(path);
  } else if (mode === "indexed") {
    out = await readIndexed(path);
  } else {
    try {
      out = await readIndexed(path);
    } catch (e) {
      out = { ...(await readStream(path)), indexed_error: e.message };
    }
  }
  process.stdout.write(toJson({ file: path, size, node: process.version, ...out }) + "\n");
}

main(process.argv.slice(2)).catch((e) => {
  process.stderr.write(`read_mcap.mjs: ${e.stack ?? e}\n`);
  process.exitCode = 1;
});
