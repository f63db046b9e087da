// Benchmark in headless Chromium: MPC control steps/s of the page's MPC cell (N = 200, H = 4)
// planned on the main thread and on 1..k Web Workers, with the cores Chromium's threads used.
// The page runs at 2× speed so that its 30 Hz simulation asks for 60 steps/s and the number
// shows what the planner sustains; the last line is the page as a visitor sees it (1×, default
// workers), capped by the 30 Hz simulation.
// Usage: node tests/bench/page.mjs URL [max_workers]
import { launchChromium } from '../browser/chromium.mjs';
import { describe, measureMpc, openMpcCell, setInput } from './mpc-cell.mjs';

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
} finally {
  await browser.close();
}
