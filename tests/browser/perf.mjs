// Measures the replay page (not a test): load time and draw time per frame.
// Usage: node perf.mjs path/to/replay.html
import { chromium } from "playwright-core";
import { pathToFileURL } from "node:url";

const file = process.argv[2];
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || "/usr/bin/chromium", headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"] });
const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
const t0 = Date.now();
await page.goto(pathToFileURL(file).href);
await page.waitForFunction(() => window.replay && window.replay.ready === true, null, { timeout: 120000 });
const load = Date.now() - t0;
const r = await page.evaluate(() => {
  const R = window.replay, K = Math.min(50, R.frames), t = [];
  for (let k = 0; k < K; k++) { const a = performance.now(); R.setFrame(Math.floor(k * (R.frames - 1) / Math.max(1, K - 1))); t.push(performance.now() - a); }
  t.sort((a, b) => a - b);
  return { robots: R.n, frames: R.frames, median_draw_ms: t[t.length >> 1], max_draw_ms: t[t.length - 1] };
});
console.log(JSON.stringify({ file, load_ms: load, ...r }));
await browser.close();
