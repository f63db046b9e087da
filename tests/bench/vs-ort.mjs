// The decoder beside onnxruntime-web in one node process, in alternating windows, so each ratio
// compares seconds next to each other rather than two processes from different minutes.
// Usage: node --experimental-wasm-relaxed-simd tests/bench/vs-ort.mjs ORT_DIR [DIST] [ROUNDS] [BATCH]
// ORT_DIR is a copy of ../shared/bench/ort/ after its README's `build_onnx.py models` and
// `npm install`; DIST a trunk build (dist/, with dist/relaxed/). Each round runs a 1 s window of
// every contestant in a rotated order; a contestant's ratio is its rate over onnxruntime-web's in
// the same round, and the summary gives the median and range of those ratios over the rounds.
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';
import { load } from './wasm.mjs';

const [ortDir, distArg = 'dist', roundsArg = '9', batchArg = '200'] = process.argv.slice(2);
if (!ortDir) throw new Error('usage: vs-ort.mjs ORT_DIR [DIST] [ROUNDS] [BATCH]');
const [dist, rounds, batch] = [resolve(distArg), Number(roundsArg), Number(batchArg)];
const WINDOW_MS = 1000;

const ortEntry = createRequire(join(resolve(ortDir), 'package.json')).resolve('onnxruntime-web');
const ort = await import(pathToFileURL(ortEntry).href);
ort.env.wasm.wasmPaths = dirname(ortEntry) + '/';
ort.env.wasm.numThreads = 1;
ort.env.logLevel = 'error';
const session = await ort.InferenceSession.create(readFileSync(join(ortDir, 'models/mvae_decoder_stacked.onnx')), {
  executionProviders: ['wasm'], graphOptimizationLevel: 'all', intraOpNumThreads: 1,
});
const [F, Z] = [255, 32];
const noise = (n) => Float32Array.from({ length: n }, (_, i) => Math.sin(i * 12.9898) * 1.7);
const feeds = { z: new ort.Tensor('float32', noise(batch * Z), [batch, Z]), p: new ort.Tensor('float32', noise(batch * F), [batch, F]) };

const modelBytes = readFileSync(join(dist, 'assets/mvae.safetensors'));
const builds = [{ name: 'simd128', wasm: await load(dist) }];
try {
  builds.push({ name: 'relaxed', wasm: await load(join(dist, 'relaxed')) });
} catch (e) {
  console.log(`# relaxed build not run (${e.message.split('\n')[0]}; node needs --experimental-wasm-relaxed-simd)`);
}

// A window: calls (rows decoded) per second. The kernel runs `iters` calls per wasm entry, resized
// after each entry so that one takes about 50 ms.
const contestants = [['onnxruntime-web', async () => {
  let runs = 0;
  const t0 = performance.now();
  while (performance.now() - t0 < WINDOW_MS) {
    await session.run(feeds);
    runs++;
  }
  return (runs * batch) / ((performance.now() - t0) / 1000);
}]];
for (const { name, wasm } of builds) {
  const model = new wasm.Model(modelBytes);
  for (const int16 of [false, true]) {
    let iters = 1;
    contestants.push([`${name} ${int16 ? 'int16' : 'f32'}`, async () => {
      let calls = 0;
      const t0 = performance.now();
      while (performance.now() - t0 < WINDOW_MS) {
        const t = performance.now();
        wasm.run_kernel_decoder(model, batch, iters, int16);
        calls += iters;
        iters = Math.max(1, Math.round(iters * 50 / Math.max(1, performance.now() - t)));
      }
      return (calls * batch) / ((performance.now() - t0) / 1000);
    }]);
  }
}

console.log(`# batch ${batch}, 1 thread, ${rounds} rounds of ${contestants.length} windows of ${WINDOW_MS} ms, node ${process.version}`);
for (const [, run] of contestants) await run(); // warm-up: V8 optimises wasm after its baseline tier
const rates = contestants.map(() => []);
for (let r = 0; r < rounds; r++) {
  for (let j = 0; j < contestants.length; j++) {
    const i = (j + r) % contestants.length;
    rates[i].push(await contestants[i][1]());
  }
  console.log(`round ${r + 1}: ${contestants.map(([n], i) => `${n} ${rates[i][r].toFixed(0)}`).join(', ')}`);
}
const median = (v) => [...v].sort((a, b) => a - b)[Math.floor(v.length / 2)];
const range = (v) => `${Math.min(...v).toFixed(2)}–${Math.max(...v).toFixed(2)}`;
for (let i = 1; i < contestants.length; i++) {
  const ratio = rates[i].map((v, r) => v / rates[0][r]);
  console.log(`${contestants[i][0].padEnd(13)} ÷ onnxruntime-web: median ${median(ratio).toFixed(2)} ×, range ${range(ratio)} ` +
    `(rows/s median ${median(rates[i]).toFixed(0)}; onnxruntime-web ${median(rates[0]).toFixed(0)})`);
}
process.exit(0); // onnxruntime-web's threaded build keeps node alive otherwise
