// Soak test: the whole page (every cell on screen, 1×, default MPC workers) left running in
// headless Chromium. Checks that nothing is reported (console, page errors, the error box), that
// the page's JS heap (after a forced collection) and the wasm memories (the page's instance and
// the MPC leader worker's) stay flat from the first sample to the last, and that the MPC cell's
// control rate holds. Prints the numbers the reliability note quotes.
// Usage: node tests/browser/soak.mjs URL [seconds = 600]
import { launchChromium } from './chromium.mjs';
import assert from 'node:assert/strict';

const url = process.argv[2];
const seconds = Number(process.argv[3] ?? 600);
// The control rate is counted over a window at the start and one at the end.
const windowS = Math.min(30, seconds / 4);
// Growth allowed from the first sample to the last. The heap after a forced collection moves by
// a few hundred KiB as V8 tiers code up and caches fill; a leak of one object per step (30 Hz,
// a dozen cells) passes this within a minute. Wasm memory only grows, in 64 KiB pages, from
// allocation high-water marks, which the warm-up reaches.
const HEAP_SLACK = 2 * 2 ** 20;
const WASM_SLACK = 1 * 2 ** 20;
const MiB = (b) => (b / 2 ** 20).toFixed(2);

const browser = await launchChromium();
try {
  const page = await browser.newPage({ viewport: { width: 1100, height: 7000 } });
  const errors = [];
  page.on('console', (m) => m.type() === 'error' && errors.push(m.text()));
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto(url);
  await page.waitForFunction(() => document.getElementById('status')?.textContent === 'ready', null, { timeout: 60000 });
  const cdp = await page.context().newCDPSession(page);
  const sample = async () => {
    await cdp.send('HeapProfiler.collectGarbage');
    const { usedSize } = await cdp.send('Runtime.getHeapUsage');
    const s = await page.evaluate(() => window.mvae.status());
    const resets = Object.entries(s.cells).filter(([, c]) => c.resets).map(([k, c]) => `${k} ${c.resets}`);
    return { t: Date.now(), heap: usedSize, wasm: s.wasmMemoryBytes, worker: s.cells.mpc.leaderWorkerMemoryBytes,
      control: s.cells.mpc.controlSteps, lastError: s.lastError, resets: resets.join(', ') || 'none' };
  };
  const show = (label, s) => console.log(`${label}: JS heap ${MiB(s.heap)} MiB, wasm ${MiB(s.wasm)} MiB, MPC leader worker wasm ${s.worker === null ? '-' : MiB(s.worker)} MiB, resets: ${s.resets}`);
  const rate = (a, b) => (b.control - a.control) / ((b.t - a.t) / 1000);

  // Warm-up: workers started, V8's optimising tier in, the value maps computed once.
  await page.waitForTimeout(10000);
  const t0 = Date.now();
  const first = await sample();
  show('start', first);
  await page.waitForTimeout(windowS * 1000);
  const early = await sample();
  let last = early;
  for (let m = 1; Date.now() - t0 < (seconds - windowS) * 1000; m++) {
    const next = t0 + Math.min(m * 60, seconds - windowS) * 1000;
    await page.waitForTimeout(Math.max(0, next - Date.now()));
    last = await sample();
    show(`${((last.t - t0) / 60000).toFixed(1)} min`, last);
  }
  await page.waitForTimeout(windowS * 1000);
  const end = await sample();
  show('end', end);
  const [r0, r1] = [rate(first, early), rate(last, end)];
  console.log(`MPC control steps/s (of 30 asked): ${r0.toFixed(1)} in the first ${windowS} s, ${r1.toFixed(1)} in the last ${windowS} s of ${seconds} s`);

  assert.deepEqual(errors, [], 'console errors');
  assert.equal(end.lastError, null);
  assert.ok(end.heap - first.heap <= HEAP_SLACK, `JS heap grew ${MiB(end.heap - first.heap)} MiB`);
  assert.ok(end.wasm - first.wasm <= WASM_SLACK, `wasm memory grew ${MiB(end.wasm - first.wasm)} MiB`);
  if (first.worker !== null) assert.ok(end.worker - first.worker <= WASM_SLACK, `worker wasm memory grew ${MiB(end.worker - first.worker)} MiB`);
  // Half the early rate: far outside the window-to-window noise, well inside a leak's slowdown.
  assert.ok(r1 >= 0.5 * r0, `MPC control rate fell from ${r0.toFixed(1)} to ${r1.toFixed(1)} steps/s`);
  console.log('soak: ok');
} finally {
  await browser.close();
}
