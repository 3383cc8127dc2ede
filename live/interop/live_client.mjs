// A Foxglove client of qcar-live made of the field's own packages: connects
// with @foxglove/ws-protocol's FoxgloveClient (over the `ws` package),
// subscribes to every advertised channel, decodes every message with
// @foxglove/omgidl-serialization's MessageReader built from the channel's
// advertised omgidl schema (root type = schemaName), and prints what it got
// as one JSON object when the server closes the connection (qcar-live's
// final status comes first) or --timeout passes.
//
//   node live_client.mjs --url ws://127.0.0.1:PORT [--timeout S] [--ready FILE] [--out FILE]
//
// The JSON goes to --out FILE (written whole at the end) or stdout.
// --ready FILE is written once every channel is subscribed (the C++ test
// starts the run then). Strict: a channel that is not cdr/omgidl, a schema
// that does not parse, a message that does not decode or decodes to the
// wrong length, a binary frame for an unknown subscription - exit 1 with
// the reason on stderr.
//
// Output: channels (id, topic, encodings, schema name), per topic the count,
// every measurement (seq, t, xr, xb, xw, ab, vb, vw, fhyd, p1, p2, xs) and
// command (seq, t, ua, controller) decoded, the statuses, the number of time
// frames and whether they never went backwards, the close code and reason,
// and the message rate it received.
import FoxgloveClientModule from "@foxglove/ws-protocol";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import WebSocket from "ws";
import { renameSync, writeFileSync } from "node:fs";
import process from "node:process";

const FoxgloveClient = FoxgloveClientModule.FoxgloveClient ?? FoxgloveClientModule.default ?? FoxgloveClientModule;

function arg(name, dflt) {
  const i = process.argv.indexOf(name);
  return i >= 0 && i + 1 < process.argv.length ? process.argv[i + 1] : dflt;
}
const url = arg("--url");
const timeout = Number(arg("--timeout", "120"));
const readyFile = arg("--ready");
const outFile = arg("--out");
if (!url) {
  console.error("usage: node live_client.mjs --url ws://HOST:PORT [--timeout S] [--ready FILE]");
  process.exit(2);
}

function fail(why) {
  console.error("live_client: " + why);
  process.exit(1);
}

const num = (v) => (typeof v === "bigint" ? Number(v) : v);
const out = {
  server: null, channels: [], counts: {}, measurements: [], commands: [], statuses: [], time_frames: 0,
  time_monotonic: true, close_code: null, close_reason: "", first_ms: null, last_ms: null,
};
const readers = new Map();  // subscription id -> {topic, reader}
let lastTime = 0n;
let advertised = false;

const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
client.on("error", (e) => fail("connection error: " + (e?.message ?? e)));
client.on("serverInfo", (info) => {
  out.server = { name: info.name, capabilities: info.capabilities, metadata: info.metadata ?? {} };
});
client.on("status", (s) => out.statuses.push({ level: s.level, message: s.message, id: s.id ?? null }));
client.on("time", (t) => {
  ++out.time_frames;
  if (t.timestamp < lastTime) out.time_monotonic = false;
  lastTime = t.timestamp;
});
client.on("advertise", (channels) => {
  for (const ch of channels) {
    if (ch.encoding !== "cdr") fail(`channel ${ch.topic}: encoding ${ch.encoding}, expected cdr`);
    if (ch.schemaEncoding !== "omgidl") fail(`channel ${ch.topic}: schema encoding ${ch.schemaEncoding}, expected omgidl`);
    let reader;
    try {
      reader = new MessageReader(ch.schemaName, parseIDL(ch.schema));
    } catch (e) {
      fail(`channel ${ch.topic}: schema ${ch.schemaName} does not parse: ${e.message}`);
    }
    const sub = client.subscribe(ch.id);
    readers.set(sub, { topic: ch.topic, reader });
    out.channels.push({ id: ch.id, topic: ch.topic, encoding: ch.encoding, schemaName: ch.schemaName,
                        schemaEncoding: ch.schemaEncoding });
    out.counts[ch.topic] = 0;
  }
  if (!advertised && readyFile) writeFileSync(readyFile, "subscribed\n");
  advertised = true;
});
client.on("message", ({ subscriptionId, data }) => {
  const r = readers.get(subscriptionId);
  if (!r) fail(`message for unknown subscription ${subscriptionId}`);
  const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  let m;
  try {
    m = r.reader.readMessage(bytes);
  } catch (e) {
    fail(`${r.topic}: message does not decode: ${e.message}`);
  }
  const now = performance.now();
  if (out.first_ms === null) out.first_ms = now;
  out.last_ms = now;
  ++out.counts[r.topic];
  if (r.topic === "qcar/measurement")
    out.measurements.push([num(m.seq), m.t, m.xr, m.xb, m.xw, m.ab, m.vb, m.vw, m.fhyd, m.p1, m.p2, m.xs]);
  else if (r.topic === "qcar/command") out.commands.push([num(m.seq), m.t, m.ua, num(m.controller)]);
});

function finish() {
  const total = Object.values(out.counts).reduce((a, b) => a + b, 0);
  const span_s = out.first_ms !== null ? (out.last_ms - out.first_ms) / 1e3 : 0;
  out.messages = total;
  out.rate_per_s = span_s > 0 ? total / span_s : 0;
  if (outFile) {
    writeFileSync(outFile + ".tmp", JSON.stringify(out) + "\n");
    renameSync(outFile + ".tmp", outFile);
    process.exit(0);
  }
  process.stdout.write(JSON.stringify(out) + "\n", () => process.exit(0));
}
client.on("close", (ev) => {
  out.close_code = ev?.code ?? null;
  out.close_reason = String(ev?.reason ?? "");
  finish();
});
setTimeout(() => {
  out.close_reason = "timeout";
  finish();
}, timeout * 1000);
