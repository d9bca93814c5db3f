// Drives the web build in Debian's headless Chromium: the page loads without console errors,
// the canvas shows the cloth, holding D moves the pins, a narrow window still draws.
// Usage: node web/test/browser.mjs DIST_DIR   (scripts/web.sh test). Screenshots go to
// target/web-test/.
import { createServer } from "node:http";
import { readFile, mkdir, writeFile } from "node:fs/promises";
import { extname, join, resolve } from "node:path";
import { chromium } from "playwright-core";
import { PNG } from "pngjs";

const dist = resolve(process.argv[2] ?? "dist");
const shots = resolve("target/web-test");
const types = { ".html": "text/html", ".js": "text/javascript", ".wasm": "application/wasm", ".toml": "text/plain" };

function serve() {
  const server = createServer(async (req, res) => {
    const asked = new URL(req.url, "http://x").pathname;
    const path = asked.endsWith("/") ? asked + "index.html" : asked;
    try {
      const body = await readFile(join(dist, path));
      res.writeHead(200, { "content-type": types[extname(path)] ?? "application/octet-stream" });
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

/** Count and mean x of the cloth's red pixels in a PNG screenshot. */
function redPixels(png) {
  const image = PNG.sync.read(png);
  let count = 0, sumX = 0;
  for (let y = 0; y < image.height; y++) {
    for (let x = 0; x < image.width; x++) {
      const i = 4 * (y * image.width + x);
      if (clothRed(image.data[i], image.data[i + 1], image.data[i + 2])) {
        count++;
        sumX += x;
      }
    }
  }
  return { count, meanX: count ? sumX / count : NaN, width: image.width };
}

const failures = [];
const check = (ok, what) => {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failures.push(what);
};

const server = await serve();
const url = `http://127.0.0.1:${server.address().port}/`;
await mkdir(shots, { recursive: true });
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium", args: FLAGS, headless: true });
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  const loading = Date.now();
  await page.goto(url);
  await page.waitForFunction(() => document.getElementById("status")?.className !== "", null, { timeout: 60000 });
  const status = await page.$eval("#status", (e) => `${e.className}: ${e.textContent}`);
  check(status.startsWith("hidden"), `the app started (status ${JSON.stringify(status)})`);
  // The first frame with cloth in it.
  let first = null, red = { count: 0 };
  while (Date.now() - loading < 60000) {
    red = redPixels(await page.screenshot());
    if (red.count > 500) { first = (Date.now() - loading) / 1000; break; }
    await page.waitForTimeout(100);
  }
  check(first !== null, `the canvas shows the cloth (${red.count} red pixels)${first !== null ? `, first at ${first.toFixed(2)} s after load` : ""}`);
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
  check(errors.length === 0, `no console errors${errors.length ? ": " + errors.join(" | ") : ""}`);
} finally {
  await browser.close();
  server.close();
}
if (failures.length) {
  console.error(`web test: ${failures.length} failed`);
  process.exit(1);
}
console.log("web test: all passed");
