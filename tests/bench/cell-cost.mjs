// Per-step page-thread cost of each cell with only that cell on screen: tells the cost of a cell's
// own work apart from the contention of a full page. Usage: node tests/bench/cell-cost.mjs URL
import { launchChromium } from '../browser/chromium.mjs';
import { chromiumCpu, coresBetween, formatCores } from './mpc-cell.mjs';

const [url] = process.argv.slice(2);
const browser = await launchChromium();
try {
  const page = await browser.newPage({ viewport: { width: 1100, height: 700 } });
  await page.goto(url);
  await page.waitForFunction(() => document.getElementById('status')?.textContent === 'ready', null, { timeout: 60000 });
  const cells = await page.evaluate(() => Object.keys(window.mvae.status().cells));
  for (const name of cells) {
    await page.locator(`#${name}-canvas`).scrollIntoViewIfNeeded();
    await page.waitForTimeout(2500);
    const sample = () => page.evaluate((n) => window.mvae.status().cells[n], name);
    const [a, t0, c0] = [await sample(), Date.now(), chromiumCpu()];
    await page.waitForTimeout(5000);
    const [b, t1, c1] = [await sample(), Date.now(), chromiumCpu()];
    const s = (t1 - t0) / 1000, steps = b.steps - a.steps;
    const cores = formatCores(coresBetween(c0, c1, s));
    console.log(`${name}: ${(steps / s).toFixed(1)} steps/s, ${((b.stepMs - a.stepMs) / steps).toFixed(2)} ms simulate + ${((b.drawMs - a.drawMs) / steps).toFixed(2)} ms draw per step (cores: ${cores})`);
  }
} finally {
  await browser.close();
}
