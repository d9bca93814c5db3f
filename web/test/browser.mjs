// Checks that dist/ is at most 15 MB, then drives the web build in Debian's headless Chromium:
// the page loads without console errors (its first frame's time and the physics' speed are
// printed against their targets, not checked), the canvas shows
// the cloth, holding D moves the pins, a narrow window still draws, a dropped bad scene gets
// the desktop's message, presets switch from the panel and the address (mesh presets too), a
// scene opens from the file chooser, a panic is shown on the page, and a browser without WebGL
// is told why. Served cross-origin isolated (as `scripts/web.sh serve` does), a site with the
// threaded build (`scripts/web.sh build --threads`) runs its physics on rayon's pool of Web
// Workers, bit for bit the native one-thread run's; served without the headers (as any static
// server), the build without threads, likewise.
// Usage: node web/test/browser.mjs DIST_DIR   (scripts/web.sh test). Screenshots go to
// target/web-test/.
import { execFileSync } from "node:child_process";
import { existsSync } from "node:fs";
import { createServer } from "node:http";
import { readFile, readdir, stat, mkdir, writeFile } from "node:fs/promises";
import { extname, join, resolve } from "node:path";
import { chromium } from "playwright-core";
import { PNG } from "pngjs";

const dist = resolve(process.argv[2] ?? "dist");
const shots = resolve("target/web-test");
const types = { ".html": "text/html", ".js": "text/javascript", ".wasm": "application/wasm", ".toml": "text/plain" };

/** Serves `dist`; `isolated`: with the headers that make the page cross-origin isolated. */
function serve(isolated) {
  const headers = isolated ? { "cross-origin-opener-policy": "same-origin", "cross-origin-embedder-policy": "require-corp" } : {};
  const server = createServer(async (req, res) => {
    const asked = new URL(req.url, "http://x").pathname;
    const path = asked.endsWith("/") ? asked + "index.html" : asked;
    try {
      const body = await readFile(join(dist, path));
      res.writeHead(200, { "content-type": types[extname(path)] ?? "application/octet-stream", ...headers });
      res.end(body);
    } catch {
      res.writeHead(404);
      res.end();
    }
  });
  return new Promise((ok) => server.listen(0, "127.0.0.1", () => ok(server)));
}

const FLAGS = [
  "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
  "--disable-background-networking", "--disable-component-update", "--disable-sync", "--disable-quic", "--no-first-run",
];

/** The gingham's red squares (as the desktop window test counts them). */
const clothRed = (r, g, b) => r > 90 && g < 80 && b < 90 && r - g > 50;

/** Count and mean x of the pixels of a PNG screenshot whose colour passes `test`. */
function pixels(png, test) {
  const image = PNG.sync.read(png);
  let count = 0, sumX = 0;
  for (let y = 0; y < image.height; y++) {
    for (let x = 0; x < image.width; x++) {
      const i = 4 * (y * image.width + x);
      if (test(image.data[i], image.data[i + 1], image.data[i + 2])) {
        count++;
        sumX += x;
      }
    }
  }
  return { count, meanX: count ? sumX / count : NaN, width: image.width };
}

/** How many pixels of row `y` of a PNG screenshot, from its left edge, pass `test` in a row. */
function leadingRun(png, y, test) {
  const image = PNG.sync.read(png);
  let x = 0;
  for (; x < image.width; x++) {
    const i = 4 * (y * image.width + x);
    if (!test(image.data[i], image.data[i + 1], image.data[i + 2])) break;
  }
  return x;
}

/** The cloth's red pixels (count and mean x). */
const redPixels = (png) => pixels(png, clothRed);
const countPixels = (png, test) => pixels(png, test).count;

/** x, y, z of every vertex of a binary little-endian PLY written by `drape run --format ply`. */
function plyPositions(bytes) {
  const end = bytes.indexOf("end_header\n") + "end_header\n".length;
  const header = bytes.subarray(0, end).toString();
  const count = Number(/element vertex (\d+)/.exec(header)[1]);
  const vertexPart = header.split("element vertex")[1].split("element")[0];
  const properties = vertexPart.split("\n").filter((l) => l.startsWith("property float"));
  if (!header.includes("binary_little_endian") || properties.length !== vertexPart.split("\n").filter((l) => l.startsWith("property")).length) {
    throw new Error("unexpected PLY layout");
  }
  const stride = 4 * properties.length;
  const view = new DataView(bytes.buffer, bytes.byteOffset + end);
  const out = [];
  for (let i = 0; i < count; i++) {
    for (let k = 0; k < 3; k++) out.push(view.getFloat32(i * stride + 4 * k, true));
  }
  return out;
}

/** Opens `address` in a 1280 x `height` page, waits for its first frame and runs `act` on it
 *  (if any; without, what the page says as it opens counts), and
 *  waits (up to 20 s) for the page's messages (or, with `where` = "status", its status line)
 *  to say something; returns the page, what it said and the console errors. */
async function opens(browser, address, act, where = "messages", height = 1800) {
  const page = await browser.newPage({ viewport: { width: 1280, height } });
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  await page.goto(address);
  if (act) {
    await page.waitForFunction(() => document.documentElement.dataset.firstFrame, null, { timeout: 60000 });
    await act(page);
  }
  const said = await page
    .waitForFunction((id) => {
      const text = document.getElementById(id).textContent;
      return (id === "status" ? text.includes("stopped") : text.includes("Opened") || text.includes("error")) && text;
    }, where, { timeout: 20000 })
    .then((handle) => handle.jsonValue(), () => page.$eval(`#${where}`, (e) => e.textContent));
  return { page, said, errors };
}

const failures = [];
// The WebAssembly physics' time per frame, compared natively once the browsers are closed.
let wasmMs = null;
const check = (ok, what) => {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failures.push(what);
};

/** The least of `runs` in-page runs of the fast method on the n x n benchmark cloth, physics
 *  ms per 1/60 s frame. The least: this host's other work only ever adds time, and V8 runs a
 *  module first as its baseline compiler (Liftoff) made it, until the optimised code is ready. */
const benchMs = (page, n, seconds, runs) =>
  page.evaluate(([n, seconds, runs]) => Math.min(...Array.from({ length: runs }, () => window.drape.bench_fast_ms_per_frame(n, seconds))), [n, seconds, runs]);

/** 60 frames of the 16 x 16 benchmark with XPBD natively on one thread (`drape run`), x y z. */
let nativeFrame = null;
async function nativePositions() {
  if (!nativeFrame) {
    const folder = join(shots, "native-frames");
    execFileSync(process.env.DRAPE_CLI, ["run", "scenes/bench-hang.toml", "--integrator", "xpbd", "--substeps", "1", "--resolution", "16",
      "--duration", "1", "--fps", "60", "--out", folder, "--format", "ply", "--quiet"], { env: { ...process.env, RAYON_NUM_THREADS: "1" } });
    nativeFrame = plyPositions(await readFile(join(folder, "frame_00060.ply")));
  }
  return nativeFrame;
}

/** Checks that the page's build gives the native one-thread run's positions bit for bit. */
async function sameAsNative(page, build) {
  const native = await nativePositions();
  const wasm = await page.evaluate(() => Array.from(window.drape.bench_fast_positions(16, 60)));
  const same = native.length === wasm.length && native.every((v, i) => Object.is(v, wasm[i]));
  check(same, `${build} gives the native one-thread run's positions bit for bit (${wasm.length / 3} particles, 60 steps)`);
}

/** A 1280 x 800 page and the console errors and uncaught exceptions it reports. */
async function watchedPage(browser) {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  return { page, errors };
}

const server = await serve(true);
const url = `http://127.0.0.1:${server.address().port}/`;
const plainServer = await serve(false);
const plainUrl = `http://127.0.0.1:${plainServer.address().port}/`;
await mkdir(shots, { recursive: true });
/** Bytes of every file under `dir`. */
async function bytesUnder(dir) {
  let total = 0;
  for (const entry of await readdir(dir, { withFileTypes: true, recursive: true })) {
    if (entry.isFile()) total += (await stat(join(entry.parentPath, entry.name))).size;
  }
  return total;
}
// The threaded build is there when it was asked for (`scripts/web.sh build --threads`).
const threaded = existsSync(join(dist, "threads"));
const siteBytes = await bytesUnder(dist);
const distMB = (siteBytes - (threaded ? await bytesUnder(join(dist, "threads")) : 0)) / 1e6;
check(distMB <= 15, `dist/ without the threaded build is ${distMB.toFixed(2)} MB, at most 15 MB`);
if (threaded) console.log(`info dist/ with the threaded build is ${(siteBytes / 1e6).toFixed(2)} MB`);
const wanted = threaded ? 2 : 1;
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium", args: FLAGS, headless: true });
try {
  const { page, errors } = await watchedPage(browser);
  const loading = Date.now();
  // Two workers, whatever the cores (by itself the page takes one fewer than the cores, so on
  // two cores none: this machine's CI has two); without the threaded build, none.
  await page.goto(url + (threaded ? "?threads=2" : ""));
  await page.waitForFunction(() => document.getElementById("status")?.className !== "", null, { timeout: 60000 });
  const status = await page.$eval("#status", (e) => `${e.className}: ${e.textContent}`);
  check(status.startsWith("hidden"), `the app started (status ${JSON.stringify(status)})`);
  const isolation = await page.evaluate(() => ({ isolated: self.crossOriginIsolated, cores: navigator.hardwareConcurrency, threads: window.drape.physics_threads() }));
  check(isolation.isolated && isolation.threads === wanted,
    `served cross-origin isolated${threaded ? " with ?threads=2" : ", without the threaded build"}, the physics runs on ${isolation.threads} threads (${isolation.cores} cores)`);
  // The first frame with cloth in it.
  let first = null, red = { count: 0 };
  while (Date.now() - loading < 60000) {
    red = redPixels(await page.screenshot());
    if (red.count > 500) { first = (Date.now() - loading) / 1000; break; }
    await page.waitForTimeout(100);
  }
  check(first !== null, `the canvas shows the cloth (${red.count} red pixels)${first !== null ? `, in a screenshot ${first.toFixed(2)} s after load` : ""}`);
  // When the app presented its first frame (noted by the app itself; the screenshots above
  // take a few hundred milliseconds each under SwiftShader, so they see it late).
  // A figure here: this page starts two workers first, each instantiating the module, which
  // a page on two cores does not (the 3 s check is made on the page without threads below).
  const presented = Number(await page.evaluate(() => document.documentElement.dataset.firstFrame)) / 1000;
  console.log(`info the isolated page's first frame was presented ${presented.toFixed(2)} s after the page started loading`);
  await writeFile(join(shots, "page.png"), await page.screenshot());
  // Holding D moves the pins (and the cloth with them) to the right.
  await page.mouse.click(400, 400);
  await page.waitForTimeout(500);
  const before = redPixels(await page.screenshot());
  await page.keyboard.down("d");
  await page.waitForTimeout(1500);
  await page.keyboard.up("d");
  await page.waitForTimeout(300);
  const after = redPixels(await page.screenshot());
  await writeFile(join(shots, "after-d.png"), await page.screenshot());
  check(after.meanX - before.meanX > 15, `holding D moved the cloth right (mean x ${before.meanX.toFixed(1)} -> ${after.meanX.toFixed(1)} px)`);
  // A narrow window still draws the cloth.
  await page.setViewportSize({ width: 480, height: 800 });
  await page.waitForTimeout(1000);
  const narrow = await page.screenshot();
  await writeFile(join(shots, "narrow.png"), narrow);
  check(redPixels(narrow).count > 100, "a narrow window still shows the cloth");
  // ... and the panel keeps to its half: its rows, wider than that, scroll within it (they
  // spilled out of it once, the viewport drawn over their start: its sky reached x = 333).
  const sky = leadingRun(narrow, 20, (r, g, b) => Math.abs(r - 60) + Math.abs(g - 63) + Math.abs(b - 72) <= 12);
  check(sky >= 100 && sky <= 480 / 2 + 4, `in a narrow window the viewport keeps to its half, beside the whole panel (sky to x = ${sky})`);
  // A PNG dropped on the page becomes the cloth's texture: a blue and white check in place of
  // the red gingham.
  const image = new PNG({ width: 64, height: 64 });
  for (let i = 0; i < 64 * 64; i++) {
    const blue = ((i % 64 >> 3) + (i >> 9)) % 2 === 0;
    image.data.set(blue ? [20, 40, 200, 255] : [240, 240, 240, 255], 4 * i);
  }
  const png = Array.from(PNG.sync.write(image));
  await page.evaluate((bytes) => {
    const data = new DataTransfer();
    data.items.add(new File([new Uint8Array(bytes)], "check.png", { type: "image/png" }));
    const canvas = document.getElementById("drape");
    for (const type of ["dragenter", "dragover", "drop"]) {
      canvas.dispatchEvent(new DragEvent(type, { dataTransfer: data, bubbles: true, cancelable: true }));
    }
  }, png);
  await page.waitForTimeout(1500);
  const textured = await page.screenshot();
  await writeFile(join(shots, "texture.png"), textured);
  const blue = countPixels(textured, (r, g, b) => b > 120 && b - r > 60 && b - g > 40);
  check(blue > 500 && redPixels(textured).count < 100, `a dropped PNG textures the cloth (${blue} blue, ${redPixels(textured).count} red pixels)`);
  // A bad scene file dropped on the page: the desktop's message, naming file, line and key.
  await page.setViewportSize({ width: 1280, height: 800 });
  await page.evaluate(() => {
    const data = new DataTransfer();
    data.items.add(new File(["[cloth]\nmass = -1.0\n"], "bad.toml", { type: "text/plain" }));
    const canvas = document.getElementById("drape");
    for (const type of ["dragenter", "dragover", "drop"]) {
      canvas.dispatchEvent(new DragEvent(type, { dataTransfer: data, bubbles: true, cancelable: true }));
    }
  });
  const expected = "bad.toml:2:1: `cloth.mass`: must be greater than 0 and at most 10000, got -1";
  const notice = await page
    .waitForFunction((text) => document.getElementById("messages").textContent.includes(text), expected, { timeout: 10000 })
    .then(() => true, () => false);
  const shown = await page.$eval("#messages", (e) => e.textContent);
  check(notice, `a dropped bad scene reports ${JSON.stringify(expected)} (page says ${JSON.stringify(shown)})`);
  await writeFile(join(shots, "bad-scene.png"), await page.screenshot());
  // The fast method's speed on the 64 x 64 benchmark cloth, physics only, and at 128 x 128
  // (where the cloth is large enough to be split between threads).
  // Measured on the threaded build only: without it this page runs what the page without the
  // headers below measures.
  let threadedMs = null;
  if (threaded) {
    const ms = await benchMs(page, 64, 2.0, 5);
    // Figures, not checks: two workers and the page's spinning thread on two cores are more
    // threads than cores (the page by itself takes one worker fewer than the cores).
    console.log(`info XPBD, 64 x 64 benchmark cloth: ${ms.toFixed(2)} ms of physics per 1/60 s frame in WebAssembly on ${isolation.threads} threads`);
    threadedMs = await benchMs(page, 128, 1.0, 3);
    console.log(`info XPBD, 128 x 128 benchmark cloth: ${threadedMs.toFixed(2)} ms per frame in WebAssembly on ${isolation.threads} threads`);
  }
  if (process.env.DRAPE_CLI) await sameAsNative(page, threaded ? `the threaded build on ${isolation.threads} threads` : "the build without threads, isolated");
  check(errors.length === 0, `no console errors${errors.length ? ": " + errors.join(" | ") : ""}`);
  // Closed before the next pages open: its threads would share the two cores with them.
  await page.close();
  // A preset chosen by the address.
  // (Its notice lives 5 s from the first frame that shows it, which comes late on a loaded host.)
  const flag = await opens(browser, url + "?scene=flag", null, "messages", 800);
  check(flag.said.includes('Opened "Flag in wind"'), `?scene=flag opens the preset (${JSON.stringify(flag.said)})`);
  await flag.page.waitForTimeout(1000);
  await writeFile(join(shots, "preset-flag.png"), await flag.page.screenshot());
  await flag.page.close();
  // A preset with a mesh collider, built into the page with its OBJ file.
  const table = await opens(browser, url + "?scene=table", null, "messages", 800);
  check(table.said.includes('Opened "Tablecloth on a table"') && table.errors.length === 0,
    `?scene=table opens the mesh preset with its table (${JSON.stringify(table.said)}${table.errors.length ? "; errors: " + table.errors.join(" | ") : ""})`);
  await table.page.waitForTimeout(2000);
  await writeFile(join(shots, "preset-table.png"), await table.page.screenshot());
  await table.page.close();
  // The panel's Presets menu (positions in the panel of a 1280 x 1800 window: Scenes header,
  // then the menu and its eighth entry, "flag"; if the panel's layout changes, these move).
  const menu = await opens(browser, url, async (page) => {
    // SwiftShader draws a window this tall at a few frames per second: each click waits for
    // the frames that take it in.
    await page.mouse.click(975, 1333);
    await page.waitForTimeout(2000);
    await page.mouse.click(1005, 1433);
    await page.waitForTimeout(2000);
    await page.mouse.click(1000, 1621);
  });
  check(menu.said.includes('Opened "Flag in wind"'), `the panel's Presets menu switches to the flag (${JSON.stringify(menu.said)})`);
  await writeFile(join(shots, "preset-menu.png"), await menu.page.screenshot());
  await menu.page.close();
  // The panel's "Open file…" button: the browser's file chooser, then the scene.
  const chooser = await opens(browser, url, async (page) => {
    // Listening from before the first click (Playwright starts intercepting choosers when a
    // listener is added, and a chooser asked for before that opens unseen).
    const shown = page.waitForEvent("filechooser", { timeout: 20000 });
    await page.mouse.click(975, 1333);
    await page.waitForTimeout(2000);
    await page.mouse.click(1000, 1397);
    const dialog = await shown;
    await dialog.setFiles({ name: "curtain.toml", mimeType: "text/plain", buffer: await readFile("scenes/curtain.toml") });
  });
  check(chooser.said.includes('Opened "Curtain in a breeze"'), `a scene picked in the file chooser opens (${JSON.stringify(chooser.said)})`);
  await chooser.page.close();
  // A panic (raised on purpose) is shown on the page, not left as a frozen canvas.
  const panic = await opens(browser, url, (page) => page.evaluate(() => { try { window.drape.raise_test_panic(); } catch {} }), "status");
  check(/Drape stopped with an error[\s\S]*raised on purpose/.test(panic.said), `a panic is shown on the page (${JSON.stringify(panic.said)})`);
  await writeFile(join(shots, "panic.png"), await panic.page.screenshot());
  await panic.page.close();
  // Served without the isolation headers (any static server): the build without threads.
  const { page: plain, errors: plainErrors } = await watchedPage(browser);
  await plain.goto(plainUrl);
  await plain.waitForFunction(() => document.documentElement.dataset.firstFrame, null, { timeout: 60000 });
  const single = await plain.evaluate(() => ({ isolated: self.crossOriginIsolated, threads: window.drape.physics_threads() }));
  const plainFirst = Number(await plain.evaluate(() => document.documentElement.dataset.firstFrame)) / 1000;
  // Timings are figures, not checks (a shared host's load moves them: CI on 2026-12-22 saw
  // 3.81 s and 4.61 ms where the same build gave 1.75 s and 2.53 ms an hour before).
  check(plainFirst > 0, `the app noted its first frame (${plainFirst.toFixed(2)} s)`);
  console.log(`info the first frame was presented ${plainFirst.toFixed(2)} s after the page started loading (target 3 s: ${plainFirst <= 3 ? "met" : "NOT met"}; the build without threads, as any static server and two cores get)`);
  await plain.waitForTimeout(500);
  const plainShot = await plain.screenshot();
  await writeFile(join(shots, "page-one-thread.png"), plainShot);
  check(!single.isolated && single.threads === 1 && redPixels(plainShot).count > 500,
    `served without the isolation headers, the build without threads draws the cloth (${single.threads} thread, ${redPixels(plainShot).count} red pixels)`);
  wasmMs = await benchMs(plain, 64, 2.0, 5);
  console.log(`info XPBD, 64 x 64 benchmark cloth: ${wasmMs.toFixed(2)} ms of physics per 1/60 s frame in WebAssembly on one thread`);
  console.log(`info the 64 x 64 benchmark's physics against the target of 8 ms per frame on one thread: ${wasmMs.toFixed(2)} ms, ${wasmMs <= 8 ? "met" : "NOT met"}`);
  const singleMs = await benchMs(plain, 128, 1.0, 3);
  console.log(`info XPBD, 128 x 128 benchmark cloth: ${singleMs.toFixed(2)} ms per frame on one thread${threaded ? `; one thread / ${isolation.threads} threads = ${(singleMs / threadedMs).toFixed(2)}` : ""}`);
  if (process.env.DRAPE_CLI) await sameAsNative(plain, "the build without threads");
  check(plainErrors.length === 0, `no console errors without threads${plainErrors.length ? ": " + plainErrors.join(" | ") : ""}`);
  await plain.close();
} finally {
  await browser.close();
}
// A browser without WebGL (and so, headless here, without any GPU API) gets words, not a
// blank canvas.
const bare = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  args: [...FLAGS.filter((f) => !f.includes("swiftshader")), "--disable-webgl", "--disable-webgl2", "--disable-features=WebGPU"],
  headless: true,
});
try {
  const page = await bare.newPage({ viewport: { width: 800, height: 600 } });
  await page.goto(url);
  const said = await page
    .waitForFunction(() => document.getElementById("status").className === "error", null, { timeout: 60000 })
    .then(() => page.$eval("#status", (e) => e.textContent), () => "");
  await writeFile(join(shots, "no-webgl.png"), await page.screenshot());
  check(/WebGPU or WebGL2/.test(said), `without WebGL the page says why (${JSON.stringify(said)})`);
} finally {
  await bare.close();
  server.close();
  plainServer.close();
}
if (process.env.DRAPE_CLI && wasmMs !== null) {
  // The same run natively on one thread, in the same sitting and with no browser drawing
  // beside it (a figure, not a check; the least of three runs): on the CPU's widest vectors (AVX2, eight lanes) and,
  // with --no-avx, on SSE2's four, the width of WebAssembly's SIMD.
  // The least of three runs, as in the page.
  const nativeMs = (extra) => Math.min(...[0, 1, 2].map(() => {
    const out = execFileSync(process.env.DRAPE_CLI, ["run", "scenes/bench-hang.toml", "--integrator", "xpbd", "--substeps", "1", "--resolution", "64",
      "--duration", "2", "--summary", "-", "--quiet", ...extra], { env: { ...process.env, RAYON_NUM_THREADS: "1" } });
    const summary = JSON.parse(out);
    return (summary.wall_seconds * 1e3) / (summary.frames - 1);
  }));
  const [native, narrow] = [nativeMs([]), nativeMs(["--no-avx"])];
  console.log(`info native, one thread (${process.env.DRAPE_CLI}): ${native.toFixed(2)} ms per frame; WebAssembly / native = ${(wasmMs / native).toFixed(2)}`);
  console.log(`info native, one thread, SSE2 only (four lanes, as WebAssembly's): ${narrow.toFixed(2)} ms per frame; WebAssembly / native SSE2 = ${(wasmMs / narrow).toFixed(2)}`);
}
if (failures.length) {
  console.error(`web test: ${failures.length} failed`);
  process.exit(1);
}
console.log("web test: all passed");
