// Benchmark in headless Chromium: MPC control steps/s of the page's MPC cell (N = 200, H = 4)
// planned on the main thread and on 1..k Web Workers, with the cores Chromium's threads used.
// The page runs at 2× speed so that its 30 Hz simulation asks for 60 steps/s and the number
// shows what the planner sustains; the last line is the page as a visitor sees it (1×, default
// workers), capped by the 30 Hz simulation.
// Usage: node tests/bench/page.mjs URL [max_workers]
import { launchChromium } from '../browser/chromium.mjs';
import { chromiumCpu, coresBetween, describe, formatCores, measureMpc, openMpcCell, setInput } from './mpc-cell.mjs';

const [url, maxWorkers = '4'] = process.argv.slice(2);
const browser = await launchChromium();
try {
  const page = await openMpcCell(browser, url);
  const defaultWorkers = await page.evaluate(() => window.mvae.status().cells.mpc.workers);
  const options = await page.evaluate(() => [...document.getElementById('mpc-workers').options].map((o) => Number(o.value)));
  await setInput(page, 'speed', 2);
  for (const k of options.filter((k) => k <= Number(maxWorkers))) {
    await setInput(page, 'mpc-workers', k);
    console.log(`chromium MPC N=200 H=4, ${k ? `${k} worker(s)` : 'main thread'}: ${describe(await measureMpc(page, 8))}`);
  }
  await setInput(page, 'speed', 1);
  await setInput(page, 'mpc-workers', defaultWorkers);
  console.log(`chromium MPC N=200 H=4, page at 1× with its default ${defaultWorkers} worker(s): ${describe(await measureMpc(page, 8))}, 30 Hz simulation`);

  // Every cell on screen at once (a window tall enough for the whole page), at 1×: the steps/s
  // each cell took of the 30 its simulation asks for.
  const all = await browser.newPage({ viewport: { width: 1100, height: 7000 } });
  await all.goto(url);
  await all.waitForFunction(() => document.getElementById('status')?.textContent === 'ready', null, { timeout: 60000 });
  await all.waitForTimeout(5000);
  const sample = () => all.evaluate(() => ({ cells: window.mvae.status().cells, value: window.mvae.valueStatus?.() }));
  const [a, t0, c0] = [await sample(), Date.now(), chromiumCpu()];
  await all.waitForTimeout(8000);
  const [b, t1, c1] = [await sample(), Date.now(), chromiumCpu()];
  const rate = (x, y) => ((y - x) / ((t1 - t0) / 1000)).toFixed(1);
  const per = Object.keys(b.cells).map((k) => `${k} ${rate(a.cells[k].steps, b.cells[k].steps)}`);
  per.push(`mpc control ${rate(a.cells.mpc.controlSteps, b.cells.mpc.controlSteps)}`);
  if (b.value) per.push(`value ${rate(a.value.refreshes, b.value.refreshes)}`);
  const ms = b.value?.refreshMs ?? 0;
  const cores = formatCores(coresBetween(c0, c1, (t1 - t0) / 1000));
  console.log(`chromium, all cells visible at 1×, steps/s (value: refreshes/s, ${ms.toFixed(1)} ms of critic each): ${per.join(', ')} (cores: ${cores})`);
  // The page thread's time per second of wall clock on each cell, simulating and drawing
  // (drawing records the canvas commands; their rasterisation is the browser's, not counted here).
  const cost = Object.keys(b.cells).map((k) => `${k} ${rate(a.cells[k].stepMs, b.cells[k].stepMs)} + ${rate(a.cells[k].drawMs, b.cells[k].drawMs)}`);
  console.log(`chromium, all cells visible at 1×, page-thread ms per s (simulate + draw): ${cost.join(', ')}`);
} finally {
  await browser.close();
}
