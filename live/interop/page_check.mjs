// Loads qcar-live's page in headless Chromium and reads back what it plots,
// over the Chrome DevTools protocol (the `ws` package as its WebSocket).
//
//   node page_check.mjs --chromium PATH --url http://127.0.0.1:PORT/ --out FILE [--timeout S] [--screenshot PNG]
//
// Every 400 ms it evaluates, in the page, a snapshot of window.qcarLive and
// of #live-state's data-* attributes; it stops when the page has been
// connected and then lost its server (the run ended and qcar-live stopped),
// or at --timeout. FILE gets {snapshots: [...], final: {the page's series:
// every plotted point (k, t, v) per series}} as JSON. Exit 1 when Chromium
// does not start or the page throws.
import { spawn } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync, writeFileSync, renameSync, existsSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import process from "node:process";
import WebSocket from "ws";

function arg(name, dflt) {
  const i = process.argv.indexOf(name);
  return i >= 0 && i + 1 < process.argv.length ? process.argv[i + 1] : dflt;
}
const chromium = arg("--chromium", "/usr/bin/chromium");
const url = arg("--url");
const outFile = arg("--out");
const timeout = Number(arg("--timeout", "90"));
const screenshot = arg("--screenshot");
if (!url || !outFile) {
  console.error("usage: node page_check.mjs --chromium PATH --url URL --out FILE [--timeout S]");
  process.exit(2);
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const profile = mkdtempSync(join(tmpdir(), "qcar-live-chromium-"));
const browser = spawn(chromium, [
  "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
  "--disable-sync", "--no-first-run", "--disable-background-timer-throttling", "--disable-renderer-backgrounding",
  `--user-data-dir=${profile}`, "--remote-debugging-port=0", "--window-size=1000,1100", "about:blank",
], { stdio: ["ignore", "ignore", "pipe"] });
let browserLog = "";
browser.stderr.on("data", (d) => { browserLog += d.toString(); });
function done(code, why) {
  if (why) console.error("page_check: " + why + (code ? "\n--- chromium stderr (tail) ---\n" + browserLog.slice(-3000) : ""));
  try { browser.kill("SIGKILL"); } catch {}
  setTimeout(() => { try { rmSync(profile, { recursive: true, force: true }); } catch {} process.exit(code); }, 300);
}
setTimeout(() => done(1, `no result within ${timeout + 30} s`), (timeout + 30) * 1000);

// Chromium writes its DevTools port into the profile once it listens.
let port = null;
for (let i = 0; i < 300 && port === null; ++i) {
  const f = join(profile, "DevToolsActivePort");
  if (existsSync(f)) {
    const lines = readFileSync(f, "utf8").split("\n");
    if (lines[0]) port = Number(lines[0]);
  }
  if (port === null) await sleep(100);
}
if (port === null) done(1, "chromium did not open its DevTools port within 30 s");
const targets = await (await fetch(`http://127.0.0.1:${port}/json/list`)).json();
const page = targets.find((t) => t.type === "page");
if (!page) done(1, "no page target");
const cdp = new WebSocket(page.webSocketDebuggerUrl);
await new Promise((res, rej) => { cdp.on("open", res); cdp.on("error", rej); });
let nextId = 1;
const pending = new Map();
const exceptions = [];
cdp.on("message", (raw) => {
  const m = JSON.parse(raw.toString());
  if (m.id && pending.has(m.id)) {
    pending.get(m.id)(m);
    pending.delete(m.id);
  } else if (m.method === "Runtime.exceptionThrown") {
    exceptions.push(m.params.exceptionDetails?.exception?.description ?? m.params.exceptionDetails?.text);
  }
});
const call = (method, params = {}) => new Promise((res) => {
  const id = nextId++;
  pending.set(id, res);
  cdp.send(JSON.stringify({ id, method, params }));
});
await call("Runtime.enable");
await call("Page.enable");
await call("Page.navigate", { url });

const snapExpr = `(() => { const L = window.qcarLive; if (!L) return null;
  const el = document.getElementById("live-state");
  return JSON.stringify({ connected: L.connected, messages: L.messages, counts: L.counts, dropped: L.dropped,
    data: Object.assign({}, el.dataset), last_seq: L.last.measurement ? L.last.measurement.seq : null,
    driver: L.driver, fallback: L.fallback, misses: L.misses, rtt_ms: L.rtt_ms, errors: L.errors,
    points: Object.fromEntries(Object.entries(L.series).map(([k, s]) => [k, s.points.length])),
    drawn: [...document.querySelectorAll("svg.qcar-plot")].map((s) => Number(s.getAttribute("data-points"))) }); })()`;
const seriesExpr = `JSON.stringify(window.qcarLive.series)`;
const snapshots = [];
let wasConnected = false;
const t0 = Date.now();
let final = null;
while ((Date.now() - t0) / 1000 < timeout) {
  await sleep(400);
  const r = await call("Runtime.evaluate", { expression: snapExpr, returnByValue: true });
  const v = r.result?.result?.value;
  if (!v) continue;
  const s = JSON.parse(v);
  s.wall_s = (Date.now() - t0) / 1000;
  snapshots.push(s);
  if (s.connected && s.messages > 0) {
    wasConnected = true;
    // The series as they are while connected (a later reconnect attempt does not clear them).
    const fr = await call("Runtime.evaluate", { expression: seriesExpr, returnByValue: true });
    final = JSON.parse(fr.result.result.value);
  }
  if (wasConnected && !s.connected) break;
}
if (screenshot) {
  const shot = await call("Page.captureScreenshot", { format: "png" });
  if (shot.result?.data) writeFileSync(screenshot, Buffer.from(shot.result.data, "base64"));
}
writeFileSync(outFile + ".tmp", JSON.stringify({ snapshots, final, exceptions }) + "\n");
renameSync(outFile + ".tmp", outFile);
done(exceptions.length ? 1 : 0, exceptions.length ? "the page threw: " + exceptions.join("; ") : "");
