// Drives the viewer in headless Chromium (playwright-core with the system's chromium):
//
//   node viewer_test.mjs URL DOF_NAME [SCREENSHOT.png]
//
// Checks that the page loads with no console error, that the canvas inside the mesh's
// projected box differs from the background, that moving the slider of DOF_NAME changes
// those pixels, and that while a motion plays every DOF slider shows the streamed frame's DOF
// value (within one slider step). Prints one JSON line of measurements; exits 1 on a failed check, 2 when
// the browser cannot be started. Run by the Rust test crates/ddc-serve/tests/viewer.rs.
import { chromium } from "playwright-core";

const [url, dofName, screenshot] = process.argv.slice(2);
if (!url || !dofName) {
  console.error("usage: node viewer_test.mjs URL DOF_NAME [SCREENSHOT.png]");
  process.exit(2);
}
const executablePath = process.env.CHROMIUM || "/usr/bin/chromium";
const TIMEOUT = 10_000;
// A pixel "differs" when its channels differ by more than this in sum (0–765).
const DIFF = 30;

let browser;
try {
  browser = await chromium.launch({
    executablePath,
    headless: true,
    args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"],
  });
} catch (e) {
  console.error(`cannot start ${executablePath}: ${e.message}`);
  process.exit(2);
}

const failures = [];
const report = {};
try {
  const page = await browser.newPage({ viewport: { width: 900, height: 600 } });
  const errors = [];
  page.on("console", (m) => {
    if (m.type() === "error") errors.push(`console: ${m.text()}`);
  });
  page.on("pageerror", (e) => errors.push(`page: ${e.message}`));
  page.on("requestfailed", (r) => errors.push(`request failed: ${r.url()} ${r.failure()?.errorText}`));
  page.on("response", (r) => {
    if (r.status() >= 400) errors.push(`HTTP ${r.status()}: ${r.url()}`);
  });

  await page.goto(url, { waitUntil: "load", timeout: TIMEOUT });
  const settled = () =>
    window.ddc && window.ddc.ready && window.ddc.poses >= 1 && window.ddc.rendered === window.ddc.poses;
  await page.waitForFunction(settled, null, { timeout: TIMEOUT });
  // Two more frames so that what is on the canvas is the settled pose.
  const twoFrames = () => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
  await page.evaluate(twoFrames);

  // Pixels inside the projected box: how many differ from the background; keep them.
  const first = await page.evaluate((diff) => {
    const box = window.ddc.projectedBox();
    const w = box.x1 - box.x0, h = box.y1 - box.y0;
    if (w < 4 || h < 4) return { box, w, h, differing: 0, fraction: 0 };
    const c = window.ddc.canvas;
    const t = document.createElement("canvas");
    t.width = c.width;
    t.height = c.height;
    const g = t.getContext("2d");
    g.drawImage(c, 0, 0);
    const data = g.getImageData(box.x0, box.y0, w, h).data;
    window.__before = { box, data };
    const [br, bg, bb] = window.ddc.background;
    let differing = 0;
    for (let i = 0; i < data.length; i += 4) {
      const d = Math.abs(data[i] - br) + Math.abs(data[i + 1] - bg) + Math.abs(data[i + 2] - bb);
      if (d > diff) differing++;
    }
    return { box, w, h, differing, fraction: differing / (w * h), poses: window.ddc.poses };
  }, DIFF);
  report.box = first.box;
  report.mesh_fraction = first.fraction;
  if (first.w * first.h < 400) failures.push(`projected box too small: ${JSON.stringify(first.box)}`);
  if (first.fraction < 0.05) {
    failures.push(`only ${(100 * first.fraction).toFixed(2)} % of the box differs from the background`);
  }

  // Move the slider: click near its upper end.
  const slider = page.locator(`input[data-dof="${dofName}"]`);
  if ((await slider.count()) !== 1) throw new Error(`no slider for DOF ${dofName}`);
  const posesBefore = await page.evaluate(() => window.ddc.poses);
  const sb = await slider.boundingBox();
  await page.mouse.click(sb.x + 0.9 * sb.width, sb.y + sb.height / 2);
  report.slider_value = Number(await slider.inputValue());
  await page.waitForFunction(
    (n) => window.ddc.poses > n && window.ddc.rendered === window.ddc.poses,
    posesBefore,
    { timeout: TIMEOUT },
  );
  await page.evaluate(twoFrames);
  const second = await page.evaluate((diff) => {
    const { box, data: before } = window.__before;
    const w = box.x1 - box.x0, h = box.y1 - box.y0;
    const c = window.ddc.canvas;
    const t = document.createElement("canvas");
    t.width = c.width;
    t.height = c.height;
    const g = t.getContext("2d");
    g.drawImage(c, 0, 0);
    const after = g.getImageData(box.x0, box.y0, w, h).data;
    let changed = 0;
    for (let i = 0; i < after.length; i += 4) {
      const d =
        Math.abs(after[i] - before[i]) + Math.abs(after[i + 1] - before[i + 1]) + Math.abs(after[i + 2] - before[i + 2]);
      if (d > diff) changed++;
    }
    return { changed, fraction: changed / (w * h) };
  }, DIFF);
  report.changed_fraction = second.fraction;
  if (second.fraction < 0.01) {
    failures.push(`moving the slider changed only ${(100 * second.fraction).toFixed(2)} % of the box`);
  }
  // Play the first motion: the sliders follow the frames as they stream in.
  const streamedBefore = await page.evaluate(() => window.ddc.streamed);
  await page.click("#play");
  await page.waitForFunction((n) => window.ddc.streamed >= n + 5, streamedBefore, { timeout: TIMEOUT });
  const snapshots = [];
  for (let k = 0; k < 3; k++) {
    snapshots.push(await page.evaluate(() => window.ddc.sliders()));
    await page.waitForTimeout(120);
  }
  await page.click("#play"); // pause
  let worst = 0, moved = 0;
  const framesSeen = new Set();
  for (const s of snapshots) {
    if (!s.playing) failures.push("the motion stopped playing before the sliders were read");
    if (!s.expected) {
      failures.push(`frame ${s.frame}: the motion's DOF frames were not loaded`);
      continue;
    }
    framesSeen.add(s.frame);
    s.values.forEach((v, i) => {
      const want = Math.min(s.max[i], Math.max(s.min[i], s.expected[i]));
      worst = Math.max(worst, Math.abs(v - want) / s.step[i]);
      if (Math.abs(v - s.rest[i]) > s.step[i]) moved++;
    });
  }
  report.sliders_follow = { frames: [...framesSeen], worst_error_steps: worst, dofs_off_rest: moved };
  if (worst > 1) failures.push(`a slider is ${worst.toFixed(2)} steps from the streamed frame's DOF value`);
  if (moved === 0) failures.push("no slider left its rest value while the motion played");
  if (framesSeen.size < 2) failures.push(`the sliders were read at one frame only: ${[...framesSeen]}`);
  if (screenshot) await page.screenshot({ path: screenshot });
  report.errors = errors;
  if (errors.length) failures.push(`console or network errors: ${errors.join(" | ")}`);
} catch (e) {
  failures.push(`viewer test: ${e.message}`);
} finally {
  await browser.close();
}

report.failures = failures;
console.log(JSON.stringify(report));
process.exit(failures.length ? 1 : 0);
