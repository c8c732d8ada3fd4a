// SPDX-License-Identifier: MIT
// The live view page served at `/`: one self-contained document (inline style and script, no external assets).
//
// The script reads /info once (size, LEDs and their hues: the legend), reads
// the MJPEG stream at /stream itself (fetch, part by part: each JPEG is drawn
// on the canvas as it arrives, with its X-Frame-Id and latency headers), and
// polls /status once a second for drops and the MCU state. All URLs are
// relative, so the page works behind a reverse proxy's path prefix.
#include "http_server.hpp"

namespace rfcam::daemon {

const std::string& live_view_page() {
    static const std::string page = R"PAGE(<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>rfcam live view</title>
<link rel="icon" href="data:,">
<style>
  :root { color-scheme: dark; }
  body { margin: 0; background: #111; color: #ddd; font: 14px/1.4 system-ui, sans-serif; }
  header { padding: 8px 16px; background: #1b1b1b; border-bottom: 1px solid #333; display: flex; gap: 16px; align-items: baseline; }
  header h1 { font-size: 16px; margin: 0; color: #fff; }
  #state { font-weight: 600; }
  .ok { color: #6c6; } .bad { color: #e66; } .warn { color: #db4; }
  main { display: flex; flex-wrap: wrap; gap: 16px; padding: 16px; align-items: flex-start; }
  #view { background: #000; max-width: 100%; height: auto; image-rendering: pixelated; border: 1px solid #333; }
  aside { width: 280px; flex: none; }
  table { border-collapse: collapse; }
  td { padding: 2px 8px 2px 0; vertical-align: top; }
  td:first-child { color: #999; }
  #legend { display: block; margin-bottom: 8px; }
  small { color: #888; }
</style>
</head>
<body>
<header><h1>rfcam live view</h1><span id="state">connecting</span><small id="camera"></small></header>
<main>
  <canvas id="view" width="640" height="480"></canvas>
  <aside>
    <canvas id="legend" width="220" height="220"></canvas>
    <small>Depth edges in the hue of the LED on their shadow side, over the dimmed M1 frame.
    Each LED is drawn where it sits on the ring (image axes), in its M1 hue.</small>
    <table>
      <tr><td>frame</td><td id="frame">-</td></tr>
      <tr><td>fps</td><td id="fps">-</td></tr>
      <tr><td>latency</td><td id="latency">-</td></tr>
      <tr><td>extraction</td><td id="extraction">-</td></tr>
      <tr><td>dropped</td><td id="dropped">-</td></tr>
      <tr><td>MCU</td><td id="mcu">-</td></tr>
      <tr><td>clients</td><td id="clients">-</td></tr>
      <tr><td>uptime</td><td id="uptime">-</td></tr>
    </table>
    <p><a href="snapshot.png" download="rfcam-snapshot.png">snapshot</a> ·
       <a href="status">status</a> · <a href="info">info</a> · <a href="metrics">metrics</a></p>
  </aside>
</main>
<script>
"use strict";
const $ = (id) => document.getElementById(id);
const view = $("view"), ctx = view.getContext("2d");
// Read by tests: frames drawn, the newest frame id drawn, the last error.
window.rfcamLive = { frames: 0, frameId: 0, error: "" };

function hsl(h) { return "hsl(" + h + ", 100%, 50%)"; }

function drawLegend(info) {
  const c = $("legend"), g = c.getContext("2d"), r = 90, cx = c.width / 2, cy = c.height / 2;
  g.clearRect(0, 0, c.width, c.height);
  g.strokeStyle = "#444"; g.lineWidth = 2;
  g.beginPath(); g.arc(cx, cy, r, 0, 2 * Math.PI); g.stroke();
  g.fillStyle = "#222"; g.beginPath(); g.arc(cx, cy, 28, 0, 2 * Math.PI); g.fill();
  g.fillStyle = "#888"; g.font = "11px system-ui"; g.textAlign = "center"; g.textBaseline = "middle";
  g.fillText("lens", cx, cy);
  const leds = (info.rig && info.rig.leds) || [];
  leds.forEach((led, i) => {
    const a = led.angle_deg * Math.PI / 180; // image axes: 0 right, 90 down
    const x = cx + r * Math.cos(a), y = cy + r * Math.sin(a);
    g.fillStyle = hsl(led.hue_deg);
    g.beginPath(); g.arc(x, y, 13, 0, 2 * Math.PI); g.fill();
    g.fillStyle = "#000"; g.font = "bold 12px system-ui";
    g.fillText(String(i + 1), x, y);
  });
}

async function loadInfo() {
  const info = await (await fetch("info", { cache: "no-store" })).json();
  if (info.width && info.height) { view.width = info.width; view.height = info.height; }
  $("camera").textContent = (info.camera || "") + " · " + (info.extractor || "") + " · " + (info.rig ? info.rig.name : "");
  drawLegend(info);
}

// One MJPEG part at a time: "--boundary", headers, Content-Length bytes of JPEG.
function indexOf(buf, len, pat, from) {
  outer: for (let i = from; i + pat.length <= len; i++) {
    for (let j = 0; j < pat.length; j++) if (buf[i + j] !== pat[j]) continue outer;
    return i;
  }
  return -1;
}

let shown = [];
async function readStream() {
  const res = await fetch("stream", { cache: "no-store" });
  if (!res.ok || !res.body) throw new Error("stream: HTTP " + res.status);
  const reader = res.body.getReader();
  const crlf2 = new TextEncoder().encode("\r\n\r\n");
  let buf = new Uint8Array(1 << 20), len = 0;
  for (;;) {
    const { value, done } = await reader.read();
    if (done) throw new Error("stream ended");
    if (len + value.length > buf.length) {
      const grown = new Uint8Array(Math.max(buf.length * 2, len + value.length));
      grown.set(buf.subarray(0, len)); buf = grown;
    }
    buf.set(value, len); len += value.length;
    for (;;) {
      const h = indexOf(buf, len, crlf2, 0);
      if (h < 0) break;
      const head = new TextDecoder().decode(buf.subarray(0, h));
      const fields = {};
      for (const line of head.split("\r\n")) {
        const k = line.indexOf(":");
        if (k > 0) fields[line.slice(0, k).trim().toLowerCase()] = line.slice(k + 1).trim();
      }
      const n = parseInt(fields["content-length"], 10);
      if (!(n >= 0)) throw new Error("stream: part without Content-Length");
      const start = h + 4, end = start + n;
      if (len < end + 2) break; // the rest of this part is still coming
      const jpeg = buf.slice(start, end);
      buf.copyWithin(0, end + 2, len); len -= end + 2;
      const bitmap = await createImageBitmap(new Blob([jpeg], { type: "image/jpeg" }));
      if (bitmap.width !== view.width || bitmap.height !== view.height) { view.width = bitmap.width; view.height = bitmap.height; }
      ctx.drawImage(bitmap, 0, 0);
      bitmap.close();
      const now = performance.now();
      shown.push(now); shown = shown.filter((t) => now - t < 2000);
      window.rfcamLive.frames++;
      window.rfcamLive.frameId = parseInt(fields["x-frame-id"], 10) || 0;
      $("frame").textContent = fields["x-frame-id"] || "-";
      $("fps").textContent = shown.length > 1 ? ((shown.length - 1) / ((now - shown[0]) / 1000)).toFixed(1) : "-";
      $("latency").textContent = (fields["x-latency-ms"] || "-") + " ms (exposure to edges)";
      $("extraction").textContent = (fields["x-extraction-ms"] || "-") + " ms";
    }
  }
}

async function pollStatus() {
  try {
    const s = await (await fetch("status", { cache: "no-store" })).json();
    const st = $("state");
    st.textContent = s.healthy ? "healthy" : "unhealthy";
    st.className = s.healthy ? "ok" : "bad";
    const reasons = Object.entries(s.dropped || {}).filter(([, v]) => v > 0).map(([k, v]) => k + " " + v);
    $("dropped").textContent = s.dropped_total + (reasons.length ? " (" + reasons.join(", ") + ")" : "");
    const m = s.mcu || {};
    const mcu = $("mcu");
    mcu.textContent = m.link + (m.link === "none" ? "" : ", fault " + m.fault + (m.armed ? ", armed" : ", not armed") +
      ", recoveries " + m.recoveries);
    mcu.className = m.link === "up" && m.armed ? "ok" : m.link === "none" ? "" : "warn";
    const c = s.clients || {};
    $("clients").textContent = c.connected + " TCP";
    $("uptime").textContent = Math.round(s.uptime_s) + " s";
  } catch (e) {
    $("state").textContent = "no status: " + e.message; $("state").className = "bad";
  }
}

async function run() {
  try { await loadInfo(); } catch (e) { window.rfcamLive.error = "info: " + e.message; }
  pollStatus(); setInterval(pollStatus, 1000);
  for (;;) {
    try { await readStream(); } catch (e) { window.rfcamLive.error = e.message; }
    await new Promise((r) => setTimeout(r, 1000)); // the daemon restarted or the network dropped: reconnect
  }
}
run();
</script>
</body>
</html>
)PAGE";
    return page;
}

} // namespace rfcam::daemon
