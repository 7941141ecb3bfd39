// Drives a run's replay.html in a real headless Chromium (playwright-core).
// SWARMFORM_RUN_DIR: an output folder of `swarmform run`; CHROMIUM: the
// browser (default /usr/bin/chromium). A screenshot goes to
// $SWARMFORM_RUN_DIR/replay-screenshot.png.
import { test } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import path from "node:path";
import { pathToFileURL } from "node:url";
import { chromium } from "playwright-core";

const dir = process.env.SWARMFORM_RUN_DIR;
assert.ok(dir, "set SWARMFORM_RUN_DIR to a swarmform run output folder");
const exe = process.env.CHROMIUM || "/usr/bin/chromium";

// trajectories.csv: the truth the page must show.
function trajectories() {
  const rows = fs.readFileSync(path.join(dir, "trajectories.csv"), "utf8").trim().split("\n").slice(1);
  const byT = new Map();
  for (const r of rows) {
    const f = r.split(",");
    const t = f[0];
    if (!byT.has(t)) byT.set(t, []);
    byT.get(t).push({ robot: +f[1], x: +f[2], y: +f[3] });
  }
  return byT;
}

const hex = h => [1, 3, 5].map(i => parseInt(h.slice(i, i + 2), 16));

test("replay draws robots where trajectories.csv says, and its controls work", async () => {
  const browser = await chromium.launch({
    executablePath: exe,
    headless: true,
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
  try {
    const page = await browser.newPage({ viewport: { width: 1100, height: 800 } });
    const errors = [];
    page.on("console", m => { if (m.type() === "error") errors.push(m.text()); });
    page.on("pageerror", e => errors.push(String(e)));
    await page.goto(pathToFileURL(path.join(dir, "replay.html")).href);
    await page.waitForFunction(() => window.replay && window.replay.ready === true);

    const traj = trajectories();
    const times = [...traj.keys()];
    const tMid = times[Math.floor(times.length / 2)];
    const k = await page.evaluate(t => window.replay.seek(t), +tMid);
    const shownT = await page.evaluate(k => window.replay.times[k], k);
    assert.ok(Math.abs(shownT - +tMid) < 1e-6, `seek landed on ${shownT}, not ${tMid}`);

    // Pixel probe: the centre of every robot has that robot's colour.
    const robots = traj.get(tMid);
    let checked = 0;
    for (const r of robots) {
      const probe = await page.evaluate(({ x, y, i }) => {
        const [px, py] = window.replay.worldToCanvas(x, y);
        const c = document.getElementById("view").getContext("2d").getImageData(Math.round(px), Math.round(py), 1, 1).data;
        return { px, py, rgb: [c[0], c[1], c[2]], want: window.replay.colourOf(i) };
      }, { x: r.x, y: r.y, i: r.robot });
      const want = hex(probe.want);
      const d = Math.max(...want.map((v, j) => Math.abs(v - probe.rgb[j])));
      assert.ok(d <= 8, `robot ${r.robot} at (${r.x}, ${r.y}) -> pixel (${probe.px.toFixed(1)}, ${probe.py.toFixed(1)}) is rgb(${probe.rgb}) not ${probe.want}`);
      checked++;
    }
    assert.equal(checked, robots.length);
    // And an empty spot far from every robot is not robot-coloured.
    const bg = await page.evaluate(() => Array.from(document.getElementById("view").getContext("2d").getImageData(2, 2, 1, 1).data).slice(0, 3));
    assert.ok(bg.every(v => v > 230), `background at the corner is rgb(${bg})`);

    // Scrub, then step forward and back.
    await page.evaluate(() => { const s = document.getElementById("scrub"); s.value = "10"; s.dispatchEvent(new Event("input")); });
    assert.equal(await page.evaluate(() => window.replay.frame()), 10);
    await page.click("#fwd");
    assert.equal(await page.evaluate(() => window.replay.frame()), 11);
    await page.click("#back");
    await page.click("#back");
    assert.equal(await page.evaluate(() => window.replay.frame()), 9);
    assert.match(await page.textContent("#time"), /t = .* s/);

    // Play for a moment at 8x: time moves; pause stops it.
    await page.selectOption("#speed", "8");
    await page.click("#play");
    await page.waitForTimeout(700);
    await page.click("#play");
    const after = await page.evaluate(() => window.replay.frame());
    assert.ok(after > 9, `playing did not advance (frame ${after})`);
    assert.equal(await page.evaluate(() => window.replay.playing()), false);

    // Hover a robot: the tooltip names it and shows estimate against truth.
    await page.evaluate(t => window.replay.seek(t), +tMid);
    const r0 = robots[0];
    const [px, py] = await page.evaluate(({ x, y }) => window.replay.worldToCanvas(x, y), r0);
    const box = await page.locator("#view").boundingBox();
    await page.mouse.move(box.x + px, box.y + py);
    const tip = await page.textContent("#tip");
    assert.match(tip, new RegExp(`robot ${r0.robot}\\b`));
    assert.match(tip, /estimate/);

    for (const mode of ["side", "phase", "row"]) await page.selectOption("#colour", mode);
    await page.screenshot({ path: path.join(dir, "replay-screenshot.png") });
    assert.deepEqual(errors, [], "console errors");
  } finally {
    await browser.close();
  }
});
