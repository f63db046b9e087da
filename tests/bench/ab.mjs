// Interleaved A/B benchmark of two builds of the page: control steps/s of the MPC cell and the
// cores Chromium's threads used, measured in alternating 8 s windows (a fresh page each) so that
// the machine's slow and quiet phases fall on both — the only fair comparison on a shared 2-core
// machine (DEVELOPERS.md). Serve each build's dist/ on its own port.
// Usage: node tests/bench/ab.mjs URL_A URL_B [rounds=6] [speed=2]
import { launchChromium } from '../browser/chromium.mjs';
import { describe, measureMpc, openMpcCell, setInput } from './mpc-cell.mjs';

const [a, b, rounds = '6', speed = '2'] = process.argv.slice(2);
const browser = await launchChromium();
const runs = { A: [], B: [] };
try {
  for (let r = 0; r < Number(rounds); r++) {
    // Alternate which goes first, so neither always follows the other's page teardown.
    for (const k of r % 2 ? ['B', 'A'] : ['A', 'B']) {
      const page = await openMpcCell(browser, k === 'A' ? a : b);
      await setInput(page, 'speed', speed);
      runs[k].push(await measureMpc(page, 8));
      await page.close();
      console.log(`round ${r + 1} ${k}: ${describe(runs[k].at(-1))}`);
    }
  }
} finally {
  await browser.close();
}
const mean = (v) => v.reduce((s, x) => s + x, 0) / v.length;
for (const [k, w] of Object.entries(runs)) {
  const cores = Object.fromEntries(Object.keys(w[0].cores).map((c) => [c, mean(w.map((x) => x.cores[c]))]));
  console.log(`mean ${k} at ${speed}×: ${describe({ rate: mean(w.map((x) => x.rate)), asked: mean(w.map((x) => x.asked)), cores })}`);
}
console.log(`B faster in ${runs.B.filter((x, i) => x.rate > runs.A[i].rate).length} of ${runs.A.length} rounds`);
