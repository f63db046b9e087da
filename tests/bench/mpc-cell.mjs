// The page's MPC cell as the Chromium benchmarks drive it (page.mjs, ab.mjs): one way to open it,
// set its controls and count its control steps, with the CPU each kind of Chromium thread used.
import { readdirSync, readFileSync, readlinkSync } from 'node:fs';

/** A fresh page at `url`, loaded, with the MPC cell scrolled into view. */
export async function openMpcCell(browser, url) {
  const page = await browser.newPage({ viewport: { width: 1100, height: 900 } });
  page.on('pageerror', (e) => console.error('page error:', e.message));
  await page.goto(url);
  await page.waitForFunction(() => document.getElementById('status')?.textContent === 'ready', null, { timeout: 60000 });
  await page.locator('#mpc-canvas').scrollIntoViewIfNeeded();
  return page;
}

/** Set a slider or select of the page as a user would. */
export const setInput = (page, id, v) => page.evaluate(([id, v]) => {
  const el = document.getElementById(id);
  el.value = String(v);
  el.dispatchEvent(new Event(el.tagName === 'SELECT' ? 'change' : 'input'));
}, [id, v]);

/**
 * CPU seconds used so far by Chromium's threads (Linux /proc), by kind: the MPC Web Workers, the
 * page's main thread, compositing (the renderer's compositor and the GPU process's display
 * compositor, which composites in software here) and all others.
 */
export function chromiumCpu() {
  const out = { workers: 0, main: 0, compositing: 0, other: 0 };
  for (const pid of readdirSync('/proc').filter((d) => /^\d+$/.test(d))) {
    try {
      if (!readlinkSync(`/proc/${pid}/exe`).includes('chromium')) continue;
      const renderer = readFileSync(`/proc/${pid}/cmdline`, 'utf8').includes('--type=renderer');
      for (const tid of readdirSync(`/proc/${pid}/task`)) {
        const stat = readFileSync(`/proc/${pid}/task/${tid}/stat`, 'utf8');
        const name = stat.slice(stat.indexOf('(') + 1, stat.lastIndexOf(')'));
        const f = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
        const kind = name.startsWith('DedicatedWorker') ? 'workers' : renderer && tid === pid ? 'main' : name.includes('Compositor') ? 'compositing' : 'other';
        out[kind] += (Number(f[11]) + Number(f[12])) / 100; // utime + stime, in USER_HZ ticks
      }
    } catch {
      // a process or thread that ended while we read it, or a host without /proc
    }
  }
  return out;
}

/** Cores each kind of thread used between two `chromiumCpu()` readings `secs` apart. */
export const coresBetween = (c0, c1, secs) => Object.fromEntries(Object.keys(c1).map((k) => [k, (c1[k] - c0[k]) / secs]));

/** Cores by kind of thread as text: `workers 1.10, main 0.58, …`. */
export const formatCores = (cores) => Object.entries(cores).map(([k, v]) => `${k} ${v.toFixed(2)}`).join(', ');

/**
 * Control steps/s of the MPC cell over `seconds`, after 4 s for the workers to start and V8 to
 * optimise their wasm (baseline tier first); the steps/s its simulation asked for (one per tick,
 * the page's speed × 30 Hz); and the cores each kind of thread used meanwhile.
 */
export async function measureMpc(page, seconds) {
  await page.waitForTimeout(4000);
  const counts = () => page.evaluate(() => {
    const c = window.mvae.status().cells.mpc;
    return [c.controlSteps, c.steps];
  });
  const [[s0, a0], t0, c0] = [await counts(), Date.now(), chromiumCpu()];
  await page.waitForTimeout(seconds * 1000);
  const [[s1, a1], t1, c1] = [await counts(), Date.now(), chromiumCpu()];
  const secs = (t1 - t0) / 1000;
  return { rate: (s1 - s0) / secs, asked: (a1 - a0) / secs, cores: coresBetween(c0, c1, secs) };
}

/** A measurement as one line. */
export const describe = ({ rate, asked, cores }) =>
  `${rate.toFixed(1)} control steps/s of ${asked.toFixed(1)} asked (cores: ${formatCores(cores)})`;
