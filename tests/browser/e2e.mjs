// Real-browser test: open the built page (dist/ served on 127.0.0.1) in headless Debian Chromium,
// wait for it to load, and check what a person would see. Screenshots go to test-output/.
// Usage: node tests/browser/e2e.mjs http://127.0.0.1:PORT/
import { launchChromium } from './chromium.mjs';
import { mkdirSync } from 'node:fs';
import assert from 'node:assert/strict';

const url = process.argv[2];
const out = 'test-output/browser';
mkdirSync(out, { recursive: true });

const browser = await launchChromium();
let failures = 0;
let passes = 0;
async function check(name, fn) {
  try {
    await fn();
    passes++;
    console.log(`ok - ${name}`);
  } catch (e) {
    failures++;
    console.log(`not ok - ${name}\n  ${e.message.split('\n').join('\n  ')}`);
  }
}

try {
  const page = await browser.newPage({ viewport: { width: 1100, height: 1400 } });
  const consoleErrors = [];
  const consoleWarnings = [];
  page.on('console', (m) => {
    if (m.type() === 'error') consoleErrors.push(m.text());
    if (m.type() === 'warning') consoleWarnings.push(m.text());
  });
  page.on('pageerror', (e) => consoleErrors.push(e.message));
  await page.goto(url);
  await page.waitForFunction(() => document.getElementById('status')?.textContent === 'ready', null, { timeout: 60000 });
  const status = await page.evaluate(() => window.mvae.status());
  console.log('status', JSON.stringify(status));

  await check('page loads its assets without errors', async () => {
    assert.ok(status.loaded.includes('assets/clips.safetensors'), JSON.stringify(status));
    assert.equal(status.lastError, null);
  });

  await check('playback canvas animates', async () => {
    const canvas = page.locator('#playback-canvas');
    const a = await canvas.screenshot({ path: `${out}/playback-1.png` });
    await page.waitForTimeout(800);
    const b = await canvas.screenshot({ path: `${out}/playback-2.png` });
    assert.ok(!a.equals(b), 'two screenshots 0.8 s apart are identical');
    const s = await page.evaluate(() => window.mvae.status().cells.playback.steps);
    assert.ok(s > 10, `only ${s} simulation steps`);
  });

  await check('random walk and plots animate', async () => {
    for (const id of ['walk-canvas', 'walk-plot', 'gating-canvas']) {
      const el = page.locator('#' + id);
      const a = await el.screenshot({ path: `${out}/${id}-1.png` });
      await page.waitForTimeout(600);
      const b = await el.screenshot({ path: `${out}/${id}-2.png` });
      assert.ok(!a.equals(b), `${id} did not change`);
    }
  });

  await check('clicking the ground in the MPC cell moves the target and the character follows', async () => {
    const canvas = page.locator('#mpc-canvas');
    await canvas.scrollIntoViewIfNeeded();
    // Cells off screen are idle: wait until this one runs (and has drawn its view) before aiming.
    await page.waitForFunction(() => window.mvae.status().cells.mpc.controlSteps > 2, null, { timeout: 20000 });
    // Aim from a known state: the paper's planner (H = 4, progress reward) heads for targets ahead
    // but can turn away from ones beside or behind it (it then circles; paper §4.2). From the reset
    // pose, a target 4.5–5 m ahead within 40° of the heading was approached by 1 m in 320 of 320
    // native trials (`cargo run --release -p trainer --example mpc_approach`). Zoom out so such a
    // point is on the canvas from any camera side; a first click focuses the cell so that `r`
    // resets it.
    const box = await canvas.boundingBox();
    await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    for (let i = 0; i < 10; i++) await page.mouse.wheel(0, 100);
    await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
    await page.keyboard.press(' '); // pause while aiming
    await page.keyboard.press('r');
    await page.waitForTimeout(200); // one frame: the follow camera moves to the reset character
    const before = await page.evaluate(() => window.mvae.status().cells.mpc);
    const aim = await page.evaluate(() => {
      const [x, z, h] = window.mvae.mpc.root();
      const c = document.getElementById('mpc-canvas');
      const candidates = [5, 4.5].flatMap((d) => [0.35, -0.35, 0.7, -0.7].map((a) => [d, a]));
      for (const [d, a] of candidates) {
        const p = [x + d * Math.sin(h + a), z + d * Math.cos(h + a)];
        const px = Array.from(window.mvae.mpc.screen_position(p[0], p[1]));
        if (px.length === 2 && px[0] > 20 && px[0] < c.width - 20 && px[1] > 20 && px[1] < c.height - 20) return { p, px, w: c.width };
      }
      return { p: null, px: [], w: c.width };
    });
    assert.equal(aim.px.length, 2, 'no point ahead of the character is on the canvas');
    const k = box.width / aim.w;
    await page.mouse.click(box.x + aim.px[0] * k, box.y + aim.px[1] * k);
    await page.keyboard.press(' ');
    const after = await page.evaluate(() => window.mvae.status().cells.mpc);
    assert.notDeepEqual(after.target, before.target, 'target did not move');
    const miss = Math.hypot(after.target[0] - aim.p[0], after.target[1] - aim.p[1]);
    assert.ok(miss < 0.2, `clicked ground point is ${miss} m from where the target went`);
    const d0 = after.distance;
    let best = d0;
    const t0 = Date.now();
    while (Date.now() - t0 < 10000 && best > d0 - 1.0) {
      await page.waitForTimeout(250);
      const s = await page.evaluate(() => window.mvae.status().cells.mpc);
      if (s.reached > after.reached) best = 0; // reached it: a new target was drawn
      else best = Math.min(best, s.distance);
    }
    await canvas.screenshot({ path: `${out}/mpc.png` });
    const s = await page.evaluate(() => window.mvae.status().cells.mpc);
    console.log(`  mpc: ${d0.toFixed(2)} m → ${best.toFixed(2)} m in ${((Date.now() - t0) / 1000).toFixed(1)} s, ` +
      `${s.controlStepsPerSecond.toFixed(1)} control steps/s with ${s.workers} workers`);
    assert.ok(best <= d0 - 1.0, `distance ${d0} → ${best}: not 1 m closer within 10 s`);
  });

  await check('MPC plans on the workers the page chose, with the relaxed-simd kernel', async () => {
    const s = await page.evaluate(() => window.mvae.status().cells.mpc);
    const chosen = await page.evaluate(() => Number(document.getElementById('mpc-workers').value));
    assert.ok(chosen >= 1, `the page chose ${chosen} workers`);
    assert.equal(s.workers, chosen, 'worker pool size');
    // Chromium validates relaxed SIMD: a broken dist/relaxed falls back to simd128 with a reason.
    assert.equal(s.workerKernelFallback, null);
    assert.equal(s.workerKernel, 'relaxed-simd');
  });

  await check('no console errors or warnings', async () => {
    assert.deepEqual(consoleErrors, []);
    assert.deepEqual(consoleWarnings, []);
  });
  await page.screenshot({ path: `${out}/page.png`, fullPage: true });
} finally {
  await browser.close();
}
console.log(`${passes} passed, ${failures} failed`);
process.exit(failures ? 1 : 0);
