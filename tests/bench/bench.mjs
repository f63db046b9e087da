// Benchmark under node: decoder calls/s of the wasm build (batch 1 and 200) and MPC control
// steps/s (N = 200, H = 4) on the main thread and spread over 1..k worker threads, each with its
// own wasm instance, as the page does with Web Workers.
// Usage: node tests/bench/bench.mjs DIST_DIR [max_workers] [module_dir] [--decoder-only] [--batches=1,8,200]
// module_dir (default DIST_DIR) picks the build, e.g. DIST_DIR/relaxed, which node 20 runs
// with --experimental-wasm-relaxed-simd. Decoder rates are the best of 3 windows, as
// ../shared/bench/ort/ort_bench.mjs reports onnxruntime-web's; --decoder-only stops after them
// (for interleaving the two); --batches sets the decoder's batch sizes (default 1,200; the page's
// cells decode 1 to 8 rows a call).
import { readFileSync } from 'node:fs';
import { Worker, isMainThread, parentPort, workerData } from 'node:worker_threads';
import { load } from './wasm.mjs';
import { join, resolve } from 'node:path';

if (!isMainThread) {
  const wasm = await load(workerData.moduleDir);
  const model = new wasm.Model(readFileSync(workerData.model));
  parentPort.on('message', (m) => {
    const out = wasm.mpc_rollouts(model, m.request, m.n, m.h, m.int16, m.seed);
    parentPort.postMessage(out, [out.buffer]);
  });
  parentPort.postMessage('ready');
} else {
  const flags = process.argv.slice(2).filter((a) => a.startsWith('--'));
  const args = process.argv.slice(2).filter((a) => !a.startsWith('--'));
  const decoderOnly = flags.includes('--decoder-only');
  const batches = (flags.find((f) => f.startsWith('--batches='))?.slice(10) ?? '1,200').split(',').map(Number);
  const dist = resolve(args[0] ?? 'dist');
  const maxWorkers = Number(args[1] ?? 4);
  const moduleDir = resolve(args[2] ?? dist);
  const build = moduleDir === dist ? 'simd128' : moduleDir.split('/').pop();
  const modelPath = join(dist, 'assets/mvae.safetensors');
  const wasm = await load(moduleDir);
  const model = new wasm.Model(readFileSync(modelPath));
  const clips = new wasm.Clips(readFileSync(join(dist, 'assets/clips.safetensors')));

  const kernel = (int16) => (m, b, i) => wasm.run_kernel_decoder(m, b, i, int16);
  for (const [name, run] of [['candle', wasm.run_decoder], [`${build} kernel`, kernel(false)], [`${build} kernel, int16`, kernel(true)]]) {
    for (const batch of batches) {
      const iters = Math.max(40, Math.round(2000 / batch));
      run(model, batch, Math.ceil(iters / 10));
      const windows = [0, 1, 2].map(() => {
        const t0 = performance.now();
        run(model, batch, iters);
        return (batch * iters) / ((performance.now() - t0) / 1000);
      });
      console.log(`wasm decoder (${name}) batch ${String(batch).padStart(3)}: best ${Math.max(...windows).toFixed(0).padStart(7)} calls/s (windows ${windows.map((w) => w.toFixed(0)).join(' / ')})`);
    }
  }
  if (decoderOnly) process.exit(0);

  // The policy cells: a control step is the policy (batch 1) and one decoder call; the value
  // map is two critics over 41 × 41 target positions.
  const policy = (name) => new wasm.PolicyFile(readFileSync(join(dist, `assets/${name}.safetensors`)));
  const rate = (step, seconds = 2) => {
    let n = 0;
    const t0 = performance.now();
    while (performance.now() - t0 < seconds * 1000) {
      step();
      n++;
    }
    return n / ((performance.now() - t0) / 1000);
  };
  const target = new wasm.TargetPolicyCell(model, clips, policy('target'), 'target', 1);
  console.log(`wasm (${build}) Target policy cell: ${rate(() => target.step()).toFixed(0)} control steps/s`);
  const joystick = new wasm.JoystickCell(model, clips, policy('joystick'), 1);
  console.log(`wasm (${build}) Joystick policy cell: ${rate(() => joystick.step()).toFixed(0)} control steps/s`);
  const value = new wasm.ValueFunctionCell(model, policy('target'));
  try {
    value.set_timed(model, policy('timed-target'));
  } catch (e) {
    console.log(`(no timed Target policy: ${e.message})`);
  }
  const refreshes = rate(() => {
    value.refresh(target.pose(), target.local_target());
    while (!value.work(421));
  });
  console.log(`wasm (${build}) value maps (2 × 41 × 41 critic calls): ${(1000 / refreshes).toFixed(1)} ms per refresh`);

  const N = 200, H = 4, seconds = 4;
  const mpc = new wasm.MpcTargetCell(model, clips, 1);
  let t0, steps;
  for (const int16 of [false, true]) {
    mpc.set_int16(int16);
    for (t0 = performance.now(), steps = 0; performance.now() - t0 < seconds * 1000; steps++) mpc.step();
    console.log(`wasm (${build}) MPC N=${N} H=${H}, ${int16 ? 'int16' : 'f32'} rollouts, main thread: ${(steps / ((performance.now() - t0) / 1000)).toFixed(1)} control steps/s`);
  }
  const int16 = mpc.int16();

  for (let k = 1; k <= maxWorkers; k++) {
    const workers = await Promise.all(
      Array.from({ length: k }, () => new Promise((res) => {
        const w = new Worker(new URL(import.meta.url), { workerData: { moduleDir, model: modelPath } });
        w.once('message', () => res(w));
      })),
    );
    const plan = (w, request, n, seed) => new Promise((res) => {
      w.once('message', (out) => res(out));
      w.postMessage({ request, n, h: H, int16, seed });
    });
    let seed = 1;
    const controlStep = async () => {
      const request = mpc.plan_request();
      const shares = await Promise.all(workers.map((w, i) => plan(w, request, Math.floor(N / k) + (i < N % k ? 1 : 0), seed++)));
      mpc.apply_rollouts(shares);
    };
    // Warm up first: a new wasm instance starts in V8's baseline tier until its hot code is optimised.
    for (t0 = performance.now(); performance.now() - t0 < 1500;) await controlStep();
    steps = 0;
    t0 = performance.now();
    while (performance.now() - t0 < seconds * 1000) {
      await controlStep();
      steps++;
    }
    console.log(`wasm (${build}) MPC N=${N} H=${H}, int16 rollouts, ${k} worker(s): ${(steps / ((performance.now() - t0) / 1000)).toFixed(1)} control steps/s`);
    workers.forEach((w) => w.terminate());
  }
}
