// SPDX-License-Identifier: MIT
// The live view in headless chromium: rfcamd on the virtual rig (bin scene), the page at `/` must draw
// at least 10 live frames, its canvas must show the edges in their LEDs' hues where the label map has
// edges (checked against /snapshot.png?layers=edges, which paints exactly the label map's edge pixels),
// a screenshot goes to OUT/live-view.png, and /metrics must parse with prometheus_client.
//   node live_view_test.mjs --rfcamd BIN --chromium BIN --source DIR --out DIR --modules NODE_MODULES
import { spawn, spawnSync } from "node:child_process";
import { createRequire } from "node:module";
import fs from "node:fs";
import path from "node:path";

const args = {};
for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].replace(/^--/, "")] = process.argv[i + 1];
for (const k of ["rfcamd", "chromium", "source", "out", "modules"])
  if (!args[k]) { console.error(`live_view_test: --${k} missing`); process.exit(2); }
const { chromium } = createRequire(path.join(args.modules, "x.js"))("playwright-core");

const started = Date.now();
const log = (m) => console.log(`[${((Date.now() - started) / 1000).toFixed(1)} s] ${m}`);
let failures = 0;
const check = (ok, what) => { console.log(`${ok ? "ok  " : "FAIL"} ${what}`); if (!ok) failures++; };

fs.mkdirSync(args.out, { recursive: true });
const config = path.join(args.out, "rfcamd.toml");
fs.writeFileSync(config, `[camera]
backend = "virtual-rig"
width = 640
height = 480
fps = 15.0
[rig]
file = "${path.join(args.source, "config/rig-8.toml")}"
[virtual_rig]
scene = "bin"
[server]
port = 0
[http]
port = 0
[health]
log_interval_s = 0
`);

const daemon = spawn(args.rfcamd, ["--config", config], { stdio: ["ignore", "pipe", "pipe"] });
let daemonLog = "";
const port = await new Promise((resolve, reject) => {
  const timer = setTimeout(() => reject(new Error("rfcamd did not start within 20 s:\n" + daemonLog)), 20000);
  const onData = (d) => {
    daemonLog += d.toString();
    const m = daemonLog.match(/http: live view on http:\/\/127\.0\.0\.1:(\d+)\//);
    if (m) { clearTimeout(timer); resolve(Number(m[1])); }
  };
  daemon.stdout.on("data", onData);
  daemon.stderr.on("data", onData);
  daemon.on("exit", (code) => { clearTimeout(timer); reject(new Error(`rfcamd exited (${code}):\n${daemonLog}`)); });
});
const base = `http://127.0.0.1:${port}/`;
log(`rfcamd serves ${base}`);

let browser;
try {
  browser = await chromium.launch({
    executablePath: args.chromium,
    headless: true,
    args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"],
  });
  const page = await browser.newPage({ viewport: { width: 1000, height: 560 } });
  const consoleErrors = [];
  page.on("console", (m) => { if (m.type() === "error") consoleErrors.push(m.text()); });
  page.on("pageerror", (e) => consoleErrors.push(String(e)));
  // No request may leave the daemon: the page is self-contained.
  const foreign = [];
  page.on("request", (r) => { if (!r.url().startsWith(base)) foreign.push(r.url()); });

  const resp = await page.goto(base);
  check(resp.status() === 200, "GET / is 200");
  check((resp.headers()["content-type"] || "").startsWith("text/html"), "GET / is text/html");
  await page.waitForFunction(() => window.rfcamLive && window.rfcamLive.frames >= 10, null, { timeout: 30000 });
  const live = await page.evaluate(() => ({ ...window.rfcamLive }));
  log(`${live.frames} live frames drawn, newest frame id ${live.frameId}`);
  check(live.frames >= 10, "at least 10 live frames drawn");
  // The status panel is filled once a second.
  await page.waitForFunction(() => document.getElementById("mcu").textContent.startsWith("up"), null, { timeout: 5000 });
  check(true, "the MCU state shows the link up");

  // The canvas against the label map: every edge pixel of the snapshot (edges only, not widened)
  // must be, on the canvas, bright and saturated in (nearly) the same hue; and the canvas' bright
  // saturated pixels must lie on edges (the M1 behind them is dimmed).
  const cmp = await page.evaluate(async () => {
    const view = document.getElementById("view");
    const w = view.width, h = view.height;
    const shown = view.getContext("2d").getImageData(0, 0, w, h).data;
    const blob = await (await fetch("snapshot.png?layers=edges", { cache: "no-store" })).blob();
    const bmp = await createImageBitmap(blob);
    const c = new OffscreenCanvas(bmp.width, bmp.height);
    const g = c.getContext("2d");
    g.drawImage(bmp, 0, 0);
    const labels = g.getImageData(0, 0, bmp.width, bmp.height).data;
    const hsv = (d, i) => {
      const r = d[i] / 255, gg = d[i + 1] / 255, b = d[i + 2] / 255;
      const mx = Math.max(r, gg, b), mn = Math.min(r, gg, b), k = mx - mn;
      let hue = 0;
      if (k > 0) {
        if (mx === r) hue = 60 * (((gg - b) / k) % 6);
        else if (mx === gg) hue = 60 * ((b - r) / k + 2);
        else hue = 60 * ((r - gg) / k + 4);
      }
      return [(hue + 360) % 360, mx ? k / mx : 0, mx];
    };
    const near = new Uint8Array(w * h); // within 2 px of a label-map edge
    let edges = 0, matched = 0, bright = 0, brightOnEdge = 0;
    for (let y = 0; y < h; y++)
      for (let x = 0; x < w; x++) {
        const i = 4 * (y * w + x);
        if (labels[i] + labels[i + 1] + labels[i + 2] === 0) continue;
        for (let dy = -2; dy <= 2; dy++)
          for (let dx = -2; dx <= 2; dx++)
            if (y + dy >= 0 && y + dy < h && x + dx >= 0 && x + dx < w) near[(y + dy) * w + x + dx] = 1;
        edges++;
        const [hl] = hsv(labels, i), [hs, ss, vs] = hsv(shown, i);
        const dh = Math.min(Math.abs(hl - hs), 360 - Math.abs(hl - hs));
        if (ss > 0.5 && vs > 0.6 && dh < 25) matched++;
      }
    for (let p = 0; p < w * h; p++) {
      const [, s, v] = hsv(shown, 4 * p);
      if (s > 0.5 && v > 0.6) { bright++; if (near[p]) brightOnEdge++; }
    }
    return { w, h, lw: bmp.width, lh: bmp.height, edges, matched, bright, brightOnEdge };
  });
  log(`label map ${cmp.edges} edge pixels, ${cmp.matched} shown in their LED's hue; ` +
      `${cmp.bright} bright saturated canvas pixels, ${cmp.brightOnEdge} on edges`);
  check(cmp.w === 640 && cmp.h === 480 && cmp.lw === 640 && cmp.lh === 480, "canvas and label map are 640x480");
  check(cmp.edges > 1000, "the label map has edges (bin scene)");
  check(cmp.matched >= 0.8 * cmp.edges, "at least 80% of the label map's edge pixels are drawn in their LED's hue");
  check(cmp.bright > 0 && cmp.brightOnEdge >= 0.9 * cmp.bright, "at least 90% of the bright saturated pixels lie on edges");

  const shot = path.join(args.out, "live-view.png");
  await page.screenshot({ path: shot, fullPage: true });
  check(fs.statSync(shot).size > 10000, `screenshot ${shot}`);
  check(foreign.length === 0, "no request leaves the daemon" + (foreign.length ? ": " + foreign.join(", ") : ""));
  check(consoleErrors.length === 0, "no script errors" + (consoleErrors.length ? ": " + consoleErrors.join("; ") : ""));

  // /metrics through prometheus_client's parser (Debian's python3-prometheus-client).
  const metrics = await (await fetch(base + "metrics")).text();
  const metricsFile = path.join(args.out, "metrics.txt");
  fs.writeFileSync(metricsFile, metrics);
  const py = spawnSync("/usr/bin/python3", [path.join(args.source, "tests/browser/check_metrics.py"), metricsFile],
                       { encoding: "utf8" });
  process.stdout.write(py.stdout + py.stderr);
  check(py.status === 0, "/metrics parses with prometheus_client and has the expected families");
} catch (e) {
  console.log("FAIL " + (e.stack || e));
  failures++;
} finally {
  if (browser) await browser.close();
  daemon.kill("SIGTERM");
  await new Promise((r) => { if (daemon.exitCode !== null) r(); else daemon.on("exit", r); });
}
log(failures ? `${failures} check(s) failed` : "all checks passed");
process.exit(failures ? 1 : 0);
