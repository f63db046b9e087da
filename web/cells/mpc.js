// Cell 2: the paper's sampling-based control on the Target task (src/web/cells/mpc_target.rs),
// planned on Web Workers (worker.js, protocol.js), on WebGPU (gpu.js) or on the page's thread.
import { gpuAdapter, isSoftware } from '../gpu.js';
import * as msg from '../protocol.js';
import { $, SEEDS, addCell, readout, slider, state } from '../page.js';

// Steps the MPC planner may owe (0.5 s): it runs in workers, so catching up does not freeze the
// page, and a worker descheduled for a moment (two cores, shared with the page) loses no steps.
const PLANNER_CATCH_UP = 15;

/**
 * MPC planning on k Web Workers, each with its own wasm instance (no SharedArrayBuffer needed).
 * Worker 0 leads the control loop (web/worker.js) and the others plan shares of the samples for
 * it over direct MessagePorts, so a busy page thread does not stall planning. Each simulation
 * tick owes the leader one control step; each step it takes comes back through `onStep`.
 * With `gpu`, one worker decodes every rollout on WebGPU (gpu.js); `onError` gets a failure
 * after the start.
 */
class MpcWorkers {
  constructor(k, modelBytes, clipBytes, onStep, { gpu = false, onError = (message) => window.mvaeReportError(message) } = {}) {
    this.gpu = gpu;
    this.workers = Array.from({ length: k }, () => new Worker('./worker.js', { type: 'module' }));
    this.epoch = 0;
    let ready = false;
    const channels = this.workers.slice(1).map(() => new MessageChannel());
    this.ready = Promise.all(this.workers.map((w, i) => new Promise((resolve, reject) => {
      w.onmessage = (e) => {
        const m = e.data;
        if (m.type === 'ready') {
          this.kernel = m.kernel;
          this.kernelFallback ??= m.fallback;
          resolve();
        } else if (m.type === 'step') {
          if (m.epoch === this.epoch) onStep(m); // else planned before the page's last change
        } else if (m.type === 'error') {
          if (ready) onError(`MPC worker: ${m.message}`);
          else reject(new Error(`MPC worker: ${m.message}`));
        }
      };
      const bytes = { modelBytes: modelBytes.slice() };
      if (i === 0) {
        const ports = channels.map((c) => c.port1);
        w.postMessage(msg.init({ role: 'leader', ...bytes, clipBytes: clipBytes.slice(), ports, maxOwed: PLANNER_CATCH_UP, gpu }), ports);
      } else {
        const port = channels[i - 1].port2;
        w.postMessage(msg.init({ role: 'follower', ...bytes, port }), [port]);
      }
    }))).then(() => {
      ready = true;
    });
  }
  get size() {
    return this.workers.length;
  }
  tick() {
    this.workers[0].postMessage(msg.tick());
  }
  /** Continue from the page's state (at the start, and after a reset, a new target or new settings). */
  sync(mpc) {
    this.epoch += 1;
    this.workers[0].postMessage(msg.sync({
      epoch: this.epoch, state: mpc.plan_request(), reached: mpc.reached(), resets: mpc.resets(),
      samples: mpc.samples(), horizon: mpc.horizon(), int16: mpc.int16(), dropOwed: state.paused,
    }));
  }
  terminate() {
    this.workers.forEach((w) => w.terminate());
  }
}

/**
 * Where the MPC plans: the workers' select (`selectEl`), the pool it starts, and the fallback
 * when a planner cannot start or fails (WebGPU → workers → this thread), with the reason in `note`.
 */
class Planner {
  constructor(mpc, selectEl, modelBytes, clipBytes, maxWorkers) {
    Object.assign(this, { mpc, selectEl, modelBytes, clipBytes, maxWorkers });
    this.pool = null;
    this.generation = 0;
    this.leaderMemoryBytes = null; // the leader worker's wasm memory, for the soak test
    this.note = '';
  }

  async set(k) {
    const generation = ++this.generation;
    this.pool?.terminate();
    this.pool = null;
    if (k !== 'gpu' && !(k > 0)) return;
    const gpu = k === 'gpu';
    // A GPU that fails while planning (a lost device) hands planning to the workers.
    const onError = (message) => {
      if (this.pool !== p) return; // a planner already replaced
      if (gpu) this.trySet(this.maxWorkers, ` (WebGPU failed: ${message})`);
      else window.mvaeReportError(message);
    };
    const p = new MpcWorkers(gpu ? 1 : k, this.modelBytes, this.clipBytes, (m) => {
      this.mpc.sync(m.state, m.reached, m.resets, m.shares);
      this.leaderMemoryBytes = m.memory;
      if (state.cells.mpc) state.cells.mpc.dirty = true;
    }, { gpu, onError });
    try {
      await p.ready;
    } catch (err) {
      p.terminate();
      throw err;
    }
    if (generation !== this.generation) return p.terminate(); // replaced while starting
    p.sync(this.mpc);
    this.pool = p;
  }

  // A planner that cannot start (no module workers, a blocked script, no WebGPU device) leaves
  // planning to the workers (after WebGPU) or to this thread, with the reason in the readout.
  async trySet(k, note = '') {
    this.selectEl.value = String(k);
    try {
      await this.set(k);
      this.note = note;
    } catch (err) {
      this.pool?.terminate();
      this.pool = null;
      const why = `${k === 'gpu' ? 'WebGPU' : 'workers'} failed to start: ${err.message ?? err}`;
      if (k === 'gpu') return this.trySet(this.maxWorkers, ` (${why})`);
      this.selectEl.value = '0';
      this.note = ` (${why})`;
    }
  }

  /** Tell the planner the page's state changed (a reset, a target, a setting). */
  sync() {
    this.pool?.sync(this.mpc);
  }

  describe() {
    const p = this.pool;
    return `planned on ${p?.gpu ? p.kernel : p ? `${p.size} worker(s), ${p.kernel}` : 'the main thread'}${this.note}`;
  }
}

/** The planner select's options: this thread, 1–8 workers, WebGPU where the browser offers it. */
async function plannerOptions(selectEl) {
  const maxWorkers = Math.max(1, Math.min(8, navigator.hardwareConcurrency || 2));
  selectEl.add(new Option('the main thread', 0));
  for (let k = 1; k <= maxWorkers; k++) selectEl.add(new Option(`${k} worker${k > 1 ? 's' : ''}`, k));
  // WebGPU rollouts where the browser offers an adapter; the default only on a real GPU (a
  // software adapter plans slower than the workers).
  const adapter = await gpuAdapter();
  const gpuKind = adapter ? (isSoftware(adapter) ? 'software' : 'hardware') : null;
  if (adapter) selectEl.add(new Option(`WebGPU${gpuKind === 'software' ? ' (software adapter)' : ''}`, 'gpu'));
  return { maxWorkers, gpuKind };
}

// The MPC's own real-time keeping, checked every ADAPT_EVERY_MS: below ADAPT_LOW control steps/s
// it plans with fewer samples at once (never below ADAPT_MIN_N). After ADAPT_UP_AFTER checks in a
// row at ADAPT_HIGH or more it takes samples back, 10 and then twice as many each time (a freed
// machine is back at the visitor's N in seconds), but not up to an N that fell behind in the last
// ADAPT_HOLD_MS: without that memory it swung between two Ns whose mean rate was below 27.
const ADAPT_EVERY_MS = 2000;
const ADAPT_LOW = 28.5;
const ADAPT_HIGH = 29.5;
const ADAPT_MIN_N = 20;
const ADAPT_UP_AFTER = 2;
const ADAPT_HOLD_MS = 30000;

/** The real-time keeper of the planner's N: `next(n, chosenN, rate, nowMs)` is the N to plan with. */
export function sampleAdapter() {
  let fast = 0; // checks in a row at full rate
  let step = 10; // the next raise
  let behind = { n: Infinity, at: -Infinity }; // the lowest N that fell behind lately, and when
  return (n, chosenN, rate, now) => {
    if (now - behind.at > ADAPT_HOLD_MS) behind = { n: Infinity, at: -Infinity };
    if (rate < ADAPT_LOW) {
      fast = 0;
      step = 10;
      if (n <= behind.n) behind = { n, at: now };
      return Math.min(n, Math.max(ADAPT_MIN_N, Math.min(n - 10, 10 * Math.floor((n * rate) / 30 / 10))));
    }
    fast = rate >= ADAPT_HIGH ? fast + 1 : 0;
    const up = Math.min(chosenN, n + step, behind.n - 10);
    if (fast < ADAPT_UP_AFTER || up <= n) return Math.min(n, chosenN);
    fast = 0;
    step *= 2;
    return up;
  };
}

export async function setupMpc({ wasm, model, clips, modelBytes, clipBytes }) {
  const mpc = new wasm.MpcTargetCell(model, clips, SEEDS.mpc);
  const selectEl = $('mpc-workers');
  const { maxWorkers, gpuKind } = await plannerOptions(selectEl);
  const planner = new Planner(mpc, selectEl, modelBytes, clipBytes, maxWorkers);
  selectEl.addEventListener('change', () => planner.trySet(selectEl.value === 'gpu' ? 'gpu' : Number(selectEl.value)));
  await planner.trySet(gpuKind === 'hardware' ? 'gpu' : maxWorkers);
  const changed = (apply) => (v) => {
    apply(v);
    planner.sync();
  };
  // N is the visitor's; with "adapt" on, the planner uses fewer samples (down to ADAPT_MIN_N) while
  // it cannot plan 30 steps a second, and goes back up to N when it can.
  let chosenN = mpc.samples();
  const adapt = sampleAdapter();
  slider('mpc-n', changed((n) => {
    chosenN = n;
    mpc.set_samples(n);
  }), { value: mpc.samples(), max: wasm.MpcTargetCell.max_samples() });
  setInterval(() => {
    const rate = mpc.steps_per_second();
    const n = mpc.samples();
    if (!$('mpc-adapt').checked || state.paused || !cell.visible || rate === 0) {
      if (!$('mpc-adapt').checked && n !== chosenN) changed((v) => mpc.set_samples(v))(chosenN);
      return;
    }
    const next = adapt(n, chosenN, rate, performance.now());
    if (next !== n) changed((v) => mpc.set_samples(v))(next);
  }, ADAPT_EVERY_MS);
  slider('mpc-h', changed((h) => mpc.set_horizon(h)), { value: mpc.horizon(), max: wasm.MpcTargetCell.max_horizon() });
  $('mpc-int16').checked = mpc.int16();
  $('mpc-int16').addEventListener('change', (e) => changed((on) => mpc.set_int16(on))(e.target.checked));
  const sim = {
    step: () => (planner.pool ? planner.pool.tick() : mpc.step()),
    draw: (...a) => mpc.draw(...a),
    orbit: (dx, dy) => mpc.orbit(dx, dy),
    zoom: (s) => mpc.zoom(s),
    reset: changed(() => mpc.reset()),
    bvh: (seconds) => mpc.bvh(seconds),
  };
  const cell = addCell('mpc', $('mpc-canvas'), sim, () => ({
    chosenSamples: chosenN,
    adapt: $('mpc-adapt').checked,
    controlSteps: mpc.steps(),
    controlStepsPerSecond: mpc.steps_per_second(),
    leaderWorkerMemoryBytes: planner.pool ? planner.leaderMemoryBytes : null,
    distance: mpc.distance(),
    target: Array.from(mpc.target()),
    reached: mpc.reached(),
    resets: mpc.resets(),
    samples: mpc.samples(),
    horizon: mpc.horizon(),
    int16: mpc.int16(),
    workers: planner.pool?.size ?? 0,
    planner: planner.pool?.gpu ? 'webgpu' : planner.pool ? 'workers' : 'main thread',
    gpuAdapter: gpuKind,
    workerKernel: planner.pool?.kernel ?? null,
    workerKernelFallback: planner.pool?.kernelFallback ?? null,
  }));
  cell.stepsDone = () => mpc.steps(); // its simulated steps are the control steps, planned by the workers
  cell.onClick = (x, y) => changed(() => mpc.click(x, y))();
  $('mpc-follow').addEventListener('change', (e) => mpc.set_follow(e.target.checked));
  window.mvae.mpc = mpc; // for tests and the console
  cell.afterDraw = readout($('mpc-readout'), () =>
    `distance ${mpc.distance().toFixed(2)} m · ${mpc.steps_per_second().toFixed(1)} control steps/s with N = ${mpc.samples()}` +
    (mpc.samples() < chosenN ? ` (of ${chosenN}: adapted to keep real time)` : '') + ` · targets reached ${mpc.reached()}` +
    (mpc.resets() ? ` · ${mpc.resets()} reset(s) after a diverged pose` : '') + ` · ${planner.describe()}`);
}
