// The page: loads assets, owns the animation loop and the controls of every cell. The
// simulation and drawing live in the wasm module (src/web/); this file only wires the UI.
import { gpuAdapter, isSoftware } from './gpu.js';
import { hasSimd, loadModule } from './simd.js';

const $ = (id) => document.getElementById(id);
const SIM_HZ = 30;
const MAX_CATCH_UP = 3;
// Steps the MPC planner may owe (0.5 s): it runs in workers, so catching up does not freeze the
// page, and a worker descheduled for a moment (two cores, shared with the page) loses no steps.
const PLANNER_CATCH_UP = 15;
// A frame longer than this (s) is a stall (a background tab, a debugger), not time to catch up.
const MAX_FRAME_S = 0.25;
// Readouts are rewritten at most this often (ms): new text lays out and paints the page again.
const READOUT_MS = 200;
// Fixed seeds: a reload shows the same walks and the same targets.
const SEEDS = { walk: 1, mpc: 2, target: 3, joystick: 4, variations: 5, path: 6, maze: 7 };
// The value maps are recomputed every this many steps of the Target cell (2 Hz at 30 Hz).
const VALUE_REFRESH_STEPS = 15;
// Critic evaluations per frame while a refresh is under way (two maps of 41 × 41 take 8 frames).
const VALUE_POINTS_PER_FRAME = 421;
// A gamepad stick or touch drag pushed less than this is at rest; a touch drag of this many
// pixels is a full push.
const STICK_DEADZONE = 0.2;
const TOUCH_STICK_PX = 60;

const state = { loaded: [], lastError: null, paused: false, speed: 1, cells: {} };

// Errors from wasm (panic hook), the workers and here end up in the page, never a blank canvas:
// each message once, with a count when it repeats (a failing step repeats every tick), and at
// most MAX_ERRORS different ones.
const MAX_ERRORS = 20;
const errors = new Map();
window.mvaeReportError = (msg) => {
  state.lastError = String(msg);
  if (!errors.has(state.lastError) && errors.size >= MAX_ERRORS) return;
  const n = (errors.get(state.lastError) ?? 0) + 1;
  errors.set(state.lastError, n);
  const e = $('error');
  e.hidden = false;
  e.textContent = [...errors].map(([m, k]) => (k > 1 ? `${m} (×${k})` : m)).join('\n');
  if (n === 1) console.error(msg);
};
window.addEventListener('error', (ev) => window.mvaeReportError(ev.message));
window.addEventListener('unhandledrejection', (ev) => window.mvaeReportError(ev.reason?.message ?? ev.reason));

// A small JSON status for tests and power users.
window.mvae = {
  status: () => ({
    loaded: state.loaded,
    paused: state.paused,
    speed: state.speed,
    lastError: state.lastError,
    wasmMemoryBytes: state.module?.wasm.wasm_memory_bytes(),
    // The build the page's thread runs (simd.js), and why not relaxed SIMD where the browser has it.
    kernel: state.module?.kernel,
    kernelFallback: state.module?.fallback,
    cells: Object.fromEntries(Object.entries(state.cells).map(([k, c]) => [k, c.status()])),
  }),
};

function setStatus(text) {
  $('status').textContent = text;
}

/** Fetch a file with a progress readout; errors name the file. */
async function fetchBytes(url) {
  const res = await fetch(url);
  if (!res.ok) throw new Error(`could not load ${url}: HTTP ${res.status}`);
  const total = Number(res.headers.get('content-length')) || 0;
  const reader = res.body.getReader();
  const chunks = [];
  let got = 0;
  for (;;) {
    const { done, value } = await reader.read();
    if (done) break;
    chunks.push(value);
    got += value.length;
    setStatus(`loading ${url}: ${total ? Math.round((100 * got) / total) + '%' : (got / 1024).toFixed(0) + ' KiB'}`);
  }
  const out = new Uint8Array(got);
  let o = 0;
  for (const c of chunks) {
    out.set(c, o);
    o += c.length;
  }
  return out;
}

/**
 * A 2D context for a canvas that the drawing code paints edge to edge: opaque, so that the
 * compositor (in software without a GPU, on the cores the MPC workers use) copies the canvas
 * instead of blending it over the page. An opaque canvas starts black; until its cell first
 * draws it shows its CSS background, as a transparent one would.
 */
function context2d(canvas) {
  const ctx = canvas.getContext('2d', { alpha: false });
  ctx.fillStyle = getComputedStyle(canvas).backgroundColor;
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  return ctx;
}

/** `fn` at most every `ms`, the latest call always run (late if need be). */
function throttle(ms, fn) {
  let last = -Infinity, timer = null;
  const run = () => {
    timer = null;
    last = performance.now();
    fn();
  };
  return () => {
    if (timer) return;
    const wait = last + ms - performance.now();
    if (wait <= 0) run();
    else timer = setTimeout(run, wait);
  };
}

/**
 * One notebook cell: a canvas with a simulation object from wasm that has
 * step(), draw(ctx, w, h), orbit(dx, dy), zoom(steps) and optional reset().
 * Adding a cell is one call to addCell.
 */
function addCell(name, canvas, sim, extraStatus = () => ({}), alsoShows = []) {
  const ctx = context2d(canvas);
  // stepMs / drawMs: main-thread time spent on the cell (tests/bench/page.mjs reports it per second).
  const cell = { sim, canvas, ctx, acc: 0, steps: 0, stepMs: 0, drawMs: 0 };
  cell.status = () => ({ steps: cell.steps, stepMs: cell.stepMs, drawMs: cell.drawMs, ...extraStatus() });
  let drag = null;
  cell.hovered = false;
  canvas.addEventListener('pointerenter', () => (cell.hovered = true));
  canvas.addEventListener('pointerleave', () => (cell.hovered = false));
  const canvasXY = (e) => {
    const r = canvas.getBoundingClientRect();
    return [((e.clientX - r.left) * canvas.width) / r.width, ((e.clientY - r.top) * canvas.height) / r.height];
  };
  canvas.addEventListener('pointerdown', (e) => {
    // A cell with a touch stick (`cell.touchStick`) steers with touch drags instead of orbiting;
    // one with a pen that is on (`cell.pen`: active(), down/move(x, y), up()) draws with drags.
    const pen = !!cell.pen?.active();
    drag = { x: e.clientX, y: e.clientY, x0: e.clientX, y0: e.clientY, moved: false, pen, stick: !pen && e.pointerType === 'touch' && !!cell.touchStick };
    if (pen) cell.pen.down(...canvasXY(e));
    cell.dirty = true;
    try {
      canvas.setPointerCapture(e.pointerId);
    } catch {
      // An event without an active pointer behind it (synthetic, or already lifted): no capture.
    }
    state.focus = name;
  });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
    if (drag.pen) cell.pen.move(...canvasXY(e));
    else if (drag.stick) cell.touchStick((e.clientX - drag.x0) / TOUCH_STICK_PX, (drag.y0 - e.clientY) / TOUCH_STICK_PX);
    else sim.orbit(dx, dy);
    cell.dirty = true;
    drag.x = e.clientX;
    drag.y = e.clientY;
  });
  const endDrag = (e) => {
    if (drag?.pen) cell.pen.up();
    else if (drag && !drag.moved && cell.onClick) cell.onClick(...canvasXY(e));
    if (drag?.stick) cell.touchStick(0, 0);
    drag = null;
  };
  canvas.addEventListener('pointerup', endDrag);
  canvas.addEventListener('pointercancel', endDrag);
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    sim.zoom(Math.sign(e.deltaY));
    cell.dirty = true;
  }, { passive: false });
  // Cells off screen neither simulate nor draw, and of a cell on screen only the elements on
  // screen are drawn: the page stays responsive however many cells it has.
  // (`alsoShows`: other elements drawn from this simulation, such as plots.)
  cell.visible = true;
  const shown = new Map();
  cell.isShown = (el) => shown.get(el) ?? true;
  const observer = new IntersectionObserver((entries) => {
    entries.forEach((e) => shown.set(e.target, e.isIntersecting));
    cell.visible = [...shown.values()].some(Boolean);
    cell.dirty = true;
  });
  [canvas, ...alsoShows].forEach((el) => observer.observe(el));
  state.cells[name] = cell;
  state.focus ??= name;
  return cell;
}

function stepCell(cell) {
  if (cell.failed) return;
  cell.beforeStep?.();
  try {
    cell.sim.step();
  } catch (err) {
    // A cell that cannot step stops (with its reason in the page); the others go on.
    cell.failed = true;
    window.mvaeReportError(err.message ?? err);
    return;
  }
  cell.steps += 1;
  cell.dirty = true;
}

// Any control or key may change what a cell shows (even while paused): redraw them all.
for (const type of ['input', 'change', 'keydown', 'click']) {
  window.addEventListener(type, () => Object.values(state.cells).forEach((c) => (c.dirty = true)));
}

let last = performance.now();
function frame(now) {
  const dt = Math.min(MAX_FRAME_S, (now - last) / 1000);
  last = now;
  for (const cell of Object.values(state.cells)) {
    if (!cell.visible) continue;
    const t0 = performance.now();
    if (!state.paused) {
      // Fixed 30 Hz simulation, drawn at the display rate. A slow frame runs at most
      // MAX_CATCH_UP steps: the simulation slows down instead of freezing the page.
      cell.acc = Math.min(cell.acc + dt * state.speed * SIM_HZ, MAX_CATCH_UP);
      while (cell.acc >= 1) {
        cell.acc -= 1;
        stepCell(cell);
      }
    }
    const t1 = performance.now();
    cell.stepMs += t1 - t0;
    // Frames between simulation steps would repeat the last picture: skip them. The canvas
    // rasterises on this thread, which MPC planning shares with its workers.
    if (!cell.dirty) continue;
    cell.dirty = false;
    if (cell.isShown(cell.canvas)) cell.sim.draw(cell.ctx, cell.canvas.width, cell.canvas.height);
    cell.afterDraw?.(cell.isShown);
    cell.drawMs += performance.now() - t1;
  }
  requestAnimationFrame(frame);
}

window.addEventListener('keydown', (e) => {
  if (e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
  const cell = state.cells[state.focus];
  if (e.key === ' ') {
    state.paused = !state.paused;
    e.preventDefault();
  } else if (e.key === 'r' && cell?.sim.reset) {
    cell.sim.reset();
  } else if (e.key === '.' && cell) {
    stepCell(cell);
  }
});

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
        w.postMessage({ type: 'init', role: 'leader', ...bytes, clipBytes: clipBytes.slice(), ports, maxOwed: PLANNER_CATCH_UP, gpu }, ports);
      } else {
        const port = channels[i - 1].port2;
        w.postMessage({ type: 'init', role: 'follower', ...bytes, port }, [port]);
      }
    }))).then(() => {
      ready = true;
    });
  }
  get size() {
    return this.workers.length;
  }
  tick() {
    this.workers[0].postMessage({ type: 'tick' });
  }
  /** Continue from the page's state (at the start, and after a reset, a new target or new settings). */
  sync(mpc) {
    this.epoch += 1;
    this.workers[0].postMessage({
      type: 'sync', epoch: this.epoch, state: mpc.plan_request(), reached: mpc.reached(), resets: mpc.resets(),
      samples: mpc.samples(), horizon: mpc.horizon(), int16: mpc.int16(),
    });
  }
  terminate() {
    this.workers.forEach((w) => w.terminate());
  }
}

/** Wire a range input to `onChange`; `range` ({ value, max }) comes from the cell, which clamps to the same. */
function slider(id, onChange, range = {}, fmt = (v) => v) {
  const el = $(id);
  const out = $(id + '-value');
  if (range.max !== undefined) el.max = range.max;
  if (range.value !== undefined) el.value = range.value;
  if (out) out.textContent = fmt(el.value);
  const update = () => {
    if (out) out.textContent = fmt(el.value);
    onChange(Number(el.value));
  };
  el.addEventListener('input', update);
  return el;
}

/** A policy file, or null with the reason shown in `infoEl` (the cells that need it stay empty). */
async function loadPolicy(wasm, name, infoEl) {
  const url = `assets/${name}.safetensors`;
  try {
    const p = new wasm.PolicyFile(await fetchBytes(url));
    state.loaded.push(url);
    return p;
  } catch (err) {
    if (infoEl) infoEl.textContent = `${url}: ${err.message ?? err}`;
    return null;
  }
}

/** Readout text written at most every READOUT_MS (new text lays out the page again). */
function readout(el, text) {
  return throttle(READOUT_MS, () => (el.textContent = text()));
}

/**
 * The Joystick cell's command from the keyboard (while the canvas is hovered or focused), a
 * gamepad's left stick (polled every step) or a touch drag, as (right, forward, speed).
 */
function joystickControls(cell, sim, speedEl, range) {
  const DIRS = { w: [0, 1], arrowup: [0, 1], s: [0, -1], arrowdown: [0, -1], a: [-1, 0], arrowleft: [-1, 0], d: [1, 0], arrowright: [1, 0] };
  const held = new Set();
  let run = false;
  let touch = [0, 0];
  const [lo, hi] = range;
  const active = () => cell.hovered || document.activeElement === cell.canvas;
  window.addEventListener('keydown', (e) => {
    if (!active() || e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
    const k = e.key.toLowerCase();
    if (k in DIRS) {
      held.add(k);
      e.preventDefault(); // arrows would scroll the page
    } else if (e.key === 'Shift') run = true;
    else if (/^[1-9]$/.test(e.key)) {
      speedEl.value = (lo + ((hi - lo) * (Number(e.key) - 1)) / 8).toFixed(1);
      speedEl.dispatchEvent(new Event('input'));
    }
  });
  window.addEventListener('keyup', (e) => {
    held.delete(e.key.toLowerCase());
    if (e.key === 'Shift') run = false;
  });
  window.addEventListener('blur', () => {
    held.clear();
    run = false;
  });
  cell.touchStick = (x, y) => (touch = [x, y]);
  const gamepad = () => [...(navigator.getGamepads?.() ?? [])].find((g) => g?.connected && g.axes.length >= 2);
  const pushed = (x, y) => Math.hypot(x, y) >= STICK_DEADZONE;
  // A stick or drag sets the speed by how far it is pushed, over the trained range.
  const bySpeed = (x, y) => lo + (hi - lo) * Math.min(1, (Math.hypot(x, y) - STICK_DEADZONE) / (1 - STICK_DEADZONE));
  cell.beforeStep = () => {
    const pad = gamepad();
    cell.gamepad = pad?.id ?? null;
    if (pad && pushed(pad.axes[0], -pad.axes[1])) return sim.set_command(pad.axes[0], -pad.axes[1], bySpeed(pad.axes[0], -pad.axes[1]));
    if (pushed(...touch)) return sim.set_command(touch[0], touch[1], bySpeed(...touch));
    const [x, y] = [...held].reduce(([x, y], k) => [x + DIRS[k][0], y + DIRS[k][1]], [0, 0]);
    sim.set_command(x, y, run ? hi : Number(speedEl.value));
  };
}

async function start(wasm) {
  try {
    const [modelBytes, clipBytes] = [await fetchBytes('assets/mvae.safetensors'), await fetchBytes('assets/clips.safetensors')];
    const model = new wasm.Model(modelBytes);
    state.loaded.push('assets/mvae.safetensors');
    const clips = new wasm.Clips(clipBytes);
    state.loaded.push('assets/clips.safetensors');
    $('model-info').textContent = `model: ${model.describe()} · ${state.module.kernel} build`;
    const clipNames = clips.names();

    // 1. Random walk (and 7. gating of one of its characters).
    const walk = new wasm.RandomWalkCell(model, clips, SEEDS.walk);
    const walkClip = $('walk-clip');
    clipNames.forEach((n, i) => walkClip.add(new Option(n, i)));
    walkClip.value = '0';
    $('walk-at').value = Math.round(wasm.RandomWalkCell.first_start_at() * 100);
    const restartWalk = () => walk.set_start(Number(walkClip.value), Number($('walk-at').value) / 100);
    walkClip.addEventListener('change', restartWalk);
    $('walk-at').addEventListener('change', restartWalk);
    $('walk-restart').addEventListener('click', restartWalk);
    $('walk-follow').addEventListener('change', (e) => walk.set_follow(e.target.checked));
    slider('walk-count', (n) => {
      walk.set_count(n);
      $('gating-char').max = n;
    }, { value: walk.count(), max: wasm.RandomWalkCell.max_count() });
    $('gating-char').max = walk.count();
    slider('gating-char', (i) => walk.select(i - 1));
    const walkStatus = () => ({ frames: walk.steps(), resets: walk.resets(), running: walk.walk_running_fraction(), mocapRunning: walk.mocap_running_fraction() });
    const walkCell = addCell('walk', $('walk-canvas'), walk, walkStatus, [$('walk-plot'), $('walk-speeds'), $('gating-canvas')]);
    const plot = context2d($('walk-plot'));
    const speeds = context2d($('walk-speeds'));
    const gating = context2d($('gating-canvas'));
    const walkResets = readout($('walk-readout'), () => (walk.resets() ? `${walk.resets()} character(s) reset after a diverged pose` : ''));
    walkCell.afterDraw = (shown) => {
      walkResets();
      if (shown(plot.canvas)) walk.draw_trajectories(plot, plot.canvas.width, plot.canvas.height);
      if (shown(speeds.canvas)) walk.draw_speed_mix(speeds, speeds.canvas.width, speeds.canvas.height);
      if (shown(gating.canvas)) walk.draw_gating(gating, gating.canvas.width, gating.canvas.height);
    };

    // 2. Sampling-based control on the Target task.
    const mpc = new wasm.MpcTargetCell(model, clips, SEEDS.mpc);
    const workersSel = $('mpc-workers');
    const maxWorkers = Math.max(1, Math.min(8, navigator.hardwareConcurrency || 2));
    workersSel.add(new Option('the main thread', 0));
    for (let k = 1; k <= maxWorkers; k++) workersSel.add(new Option(`${k} worker${k > 1 ? 's' : ''}`, k));
    // WebGPU rollouts where the browser offers an adapter; the default only on a real GPU (a
    // software adapter plans slower than the workers).
    const adapter = await gpuAdapter();
    const gpuKind = adapter ? (isSoftware(adapter) ? 'software' : 'hardware') : null;
    if (adapter) workersSel.add(new Option(`WebGPU${gpuKind === 'software' ? ' (software adapter)' : ''}`, 'gpu'));
    const planner = (v) => (v === 'gpu' ? 'gpu' : Number(v));
    let pool = null;
    let poolGeneration = 0;
    let leaderMemoryBytes = null; // the leader worker's wasm memory, for the soak test
    let workersNote = '';
    const setWorkers = async (k) => {
      const generation = ++poolGeneration;
      pool?.terminate();
      pool = null;
      if (k === 'gpu' || k > 0) {
        const gpu = k === 'gpu';
        // A GPU that fails while planning (a lost device) hands planning to the workers.
        const onError = (message) => {
          if (pool !== p) return; // a planner already replaced
          if (gpu) trySetWorkers(maxWorkers, ` (WebGPU failed: ${message})`);
          else window.mvaeReportError(message);
        };
        const p = new MpcWorkers(gpu ? 1 : k, modelBytes, clipBytes, (m) => {
          mpc.sync(m.state, m.reached, m.resets, m.shares);
          leaderMemoryBytes = m.memory;
          if (state.cells.mpc) state.cells.mpc.dirty = true;
        }, { gpu, onError });
        try {
          await p.ready;
        } catch (err) {
          p.terminate();
          throw err;
        }
        if (generation !== poolGeneration) return p.terminate(); // replaced while starting
        p.sync(mpc);
        pool = p;
      }
    };
    // A planner that cannot start (no module workers, a blocked script, no WebGPU device) leaves
    // planning to the workers (after WebGPU) or to this thread, with the reason in the readout.
    async function trySetWorkers(k, note = '') {
      workersSel.value = String(k);
      try {
        await setWorkers(k);
        workersNote = note;
      } catch (err) {
        pool?.terminate();
        pool = null;
        const why = `${k === 'gpu' ? 'WebGPU' : 'workers'} failed to start: ${err.message ?? err}`;
        if (k === 'gpu') return trySetWorkers(maxWorkers, ` (${why})`);
        workersSel.value = '0';
        workersNote = ` (${why})`;
      }
    }
    workersSel.addEventListener('change', () => trySetWorkers(planner(workersSel.value)));
    await trySetWorkers(gpuKind === 'hardware' ? 'gpu' : maxWorkers);
    slider('mpc-n', (n) => {
      mpc.set_samples(n);
      pool?.sync(mpc);
    }, { value: mpc.samples(), max: wasm.MpcTargetCell.max_samples() });
    slider('mpc-h', (h) => {
      mpc.set_horizon(h);
      pool?.sync(mpc);
    }, { value: mpc.horizon(), max: wasm.MpcTargetCell.max_horizon() });
    $('mpc-int16').checked = mpc.int16();
    $('mpc-int16').addEventListener('change', (e) => {
      mpc.set_int16(e.target.checked);
      pool?.sync(mpc);
    });
    const mpcSim = {
      step: () => (pool ? pool.tick() : mpc.step()),
      draw: (...a) => mpc.draw(...a),
      orbit: (dx, dy) => mpc.orbit(dx, dy),
      zoom: (s) => mpc.zoom(s),
      reset: () => {
        mpc.reset();
        pool?.sync(mpc);
      },
    };
    const mpcCell = addCell('mpc', $('mpc-canvas'), mpcSim, () => ({
      controlSteps: mpc.steps(),
      controlStepsPerSecond: mpc.steps_per_second(),
      leaderWorkerMemoryBytes: pool ? leaderMemoryBytes : null,
      distance: mpc.distance(),
      target: Array.from(mpc.target()),
      reached: mpc.reached(),
      resets: mpc.resets(),
      samples: mpc.samples(),
      horizon: mpc.horizon(),
      int16: mpc.int16(),
      workers: pool?.size ?? 0,
      planner: pool?.gpu ? 'webgpu' : pool ? 'workers' : 'main thread',
      gpuAdapter: gpuKind,
      workerKernel: pool?.kernel ?? null,
      workerKernelFallback: pool?.kernelFallback ?? null,
    }));
    mpcCell.onClick = (x, y) => {
      mpc.click(x, y);
      pool?.sync(mpc);
    };
    window.mvae.mpc = mpc; // for tests and the console
    mpcCell.afterDraw = readout($('mpc-readout'), () =>
      `distance ${mpc.distance().toFixed(2)} m · ${mpc.steps_per_second().toFixed(1)} control steps/s · targets reached ${mpc.reached()}` +
      (mpc.resets() ? ` · ${mpc.resets()} reset(s) after a diverged pose` : '') +
      ` · planned on ${pool?.gpu ? pool.kernel : pool ? `${pool.size} worker(s), ${pool.kernel}` : 'the main thread'}${workersNote}`);

    // 3.–8. Learned control: the policies run on this thread (a step is two small networks and
    // one decoder call at batch 1).
    const targetInfo = $('target-info');
    const [targetPolicy, noEnergyPolicy, timedPolicy, joystickPolicy, pathPolicy, mazePolicy] = [
      await loadPolicy(wasm, 'target', targetInfo),
      await loadPolicy(wasm, 'target-noenergy', targetInfo),
      await loadPolicy(wasm, 'timed-target', $('value-readout')),
      await loadPolicy(wasm, 'joystick', $('joystick-readout')),
      await loadPolicy(wasm, 'path', $('path-readout')),
      await loadPolicy(wasm, 'maze', $('maze-readout')),
    ];
    if (targetPolicy) {
      const target = new wasm.TargetPolicyCell(model, clips, targetPolicy, 'with the energy penalty', SEEDS.target);
      if (noEnergyPolicy) target.add_policy(noEnergyPolicy, 'without it', SEEDS.target);
      else $('target-mode').disabled = true;
      targetInfo.textContent = [targetPolicy, noEnergyPolicy].filter(Boolean).map((p) => p.describe()).join(' · ');
      $('target-mode').addEventListener('change', (e) => target.set_mode(Number(e.target.value)));
      $('target-respawn').addEventListener('change', (e) => target.set_respawn(e.target.checked));
      $('target-new').addEventListener('click', () => target.new_target());
      $('target-follow').addEventListener('change', (e) => target.set_follow(e.target.checked));
      const rows = () => JSON.parse(target.readout());
      const targetCell = addCell('target', $('target-canvas'), target, () => ({
        controlStepsPerSecond: target.steps_per_second(),
        policies: rows(),
      }));
      targetCell.onClick = (x, y) => target.click(x, y);
      const fmt = (v, d) => (v == null ? '–' : v.toFixed(d));
      targetCell.afterDraw = readout($('target-readout'), () =>
        rows().map((r) => `${r.label}: targets reached ${r.reached} · ${fmt(r.secondsPerTarget, 1)} s per target · ` +
          `E ${fmt(r.energy, 3)} · foot skate ${fmt(r.skateOverMocap, 2)}× the mocap's` +
          (r.diverged ? ` · ${r.diverged} reset(s) after a diverged pose` : '')).join('\n') +
        ` · ${target.steps_per_second().toFixed(1)} control steps/s`);
      window.mvae.target = target;

      const value = new wasm.ValueFunctionCell(model, targetPolicy);
      if (timedPolicy) value.set_timed(model, timedPolicy);
      const valueCanvas = $('value-canvas');
      const valueCtx = context2d(valueCanvas);
      let valueShown = false;
      let refreshedAt = -Infinity;
      const drawValue = () => value.draw(valueCtx, valueCanvas.width, valueCanvas.height);
      new IntersectionObserver((e) => {
        valueShown = e[0].isIntersecting;
        if (valueShown && value.refreshes() === 0) {
          value.refresh(target.pose(), target.local_target());
          while (!value.work(VALUE_POINTS_PER_FRAME));
          drawValue();
        }
      }).observe(valueCanvas);
      // The maps follow the character of cell 3 while the value canvas is on screen, a slice of
      // grid points per frame.
      const drawTarget = targetCell.afterDraw;
      targetCell.afterDraw = (shown) => {
        drawTarget(shown);
        if (!valueShown) return;
        if (value.pending()) {
          if (value.work(VALUE_POINTS_PER_FRAME)) drawValue();
        } else if (targetCell.steps - refreshedAt >= VALUE_REFRESH_STEPS) {
          refreshedAt = targetCell.steps;
          value.refresh(target.pose(), target.local_target());
        }
      };
      const hoverText = $('value-readout');
      valueCanvas.addEventListener('pointermove', (e) => {
        const r = valueCanvas.getBoundingClientRect();
        const [x, y] = [((e.clientX - r.left) * valueCanvas.width) / r.width, ((e.clientY - r.top) * valueCanvas.height) / r.height];
        hoverText.textContent = value.hover(x, y, valueCanvas.width, valueCanvas.height) || '\u00a0';
        drawValue();
      });
      window.mvae.valueStatus = () => ({ refreshes: value.refreshes(), refreshMs: value.refresh_ms(), timed: !!timedPolicy });

      const variations = new wasm.VariationsCell(model, clips, targetPolicy, SEEDS.variations);
      slider('variations-count', (n) => variations.set_count(n), { value: variations.count(), max: wasm.VariationsCell.max_count() });
      slider('variations-p', (p) => variations.set_probability(p), { value: variations.probability() });
      $('variations-follow').addEventListener('change', (e) => variations.set_follow(e.target.checked));
      const variationsCell = addCell('variations', $('variations-canvas'), variations, () => ({ steps: variations.steps(), reached: variations.reached() }));
      variationsCell.onClick = (x, y) => variations.click(x, y);
      window.mvae.variationsReset = () => variations.reset();
      window.mvae.variationsRoots = () => {
        const r = Array.from(variations.roots());
        return r.filter((_, i) => i % 2 === 0).map((x, i) => [x, r[2 * i + 1]]);
      };
    }
    if (joystickPolicy) {
      const joystick = new wasm.JoystickCell(model, clips, joystickPolicy, SEEDS.joystick);
      const range = Array.from(joystick.speed_range());
      const speedEl = $('joystick-speed');
      speedEl.min = range[0];
      slider('joystick-speed', () => {}, { value: ((range[0] + range[1]) / 2).toFixed(1), max: range[1] }, (v) => `${Number(v).toFixed(1)} m/s`);
      $('joystick-follow').addEventListener('change', (e) => joystick.set_follow(e.target.checked));
      const joystickCell = addCell('joystick', $('joystick-canvas'), joystick, () => ({
        controlStepsPerSecond: joystick.steps_per_second(),
        viewRight: joystick.view_heading(1, 0),
        gamepad: joystickCell.gamepad ?? null,
        ...JSON.parse(joystick.readout()),
      }));
      joystickControls(joystickCell, joystick, speedEl, range);
      const deg = (a) => ((a * 180) / Math.PI).toFixed(0);
      joystickCell.afterDraw = readout($('joystick-readout'), () => {
        const r = JSON.parse(joystick.readout());
        $('joystick-gamepad').textContent = joystickCell.gamepad ? `gamepad: ${joystickCell.gamepad}` : 'no gamepad';
        return `heading off by ${deg(r.offset)}° · speed ${(r.speed ?? 0).toFixed(2)} of ${r.desiredSpeed.toFixed(2)} m/s · ` +
          `${joystick.steps_per_second().toFixed(1)} control steps/s` + (r.diverged ? ` · ${r.diverged} reset(s) after a diverged pose` : '');
      });
      window.mvae.joystick = joystick;
    }

    if (pathPolicy) {
      const path = new wasm.PathFollowerCell(model, clips, pathPolicy, SEEDS.path);
      const [lo, hi] = Array.from(wasm.PathFollowerCell.rate_range());
      const rateEl = $('path-rate');
      rateEl.min = lo;
      slider('path-rate', (r) => path.set_rate(r), { value: 1, max: hi }, (v) => `${Number(v).toFixed(2)}×`);
      const drawBox = $('path-draw');
      const followBox = $('path-follow');
      drawBox.addEventListener('change', () => {
        path.set_drawing(drawBox.checked);
        followBox.checked = !drawBox.checked;
        path.set_follow(followBox.checked);
      });
      $('path-figure8').addEventListener('click', () => path.use_figure_eight());
      $('path-variations').addEventListener('change', (e) => path.set_variations(e.target.checked));
      followBox.addEventListener('change', () => path.set_follow(followBox.checked));
      const pathCell = addCell('path', $('path-canvas'), path, () => ({
        steps: path.steps(),
        controlStepsPerSecond: path.steps_per_second(),
        drawing: path.drawing(),
        ...JSON.parse(path.readout()),
      }));
      let penNote = '';
      pathCell.pen = {
        active: () => path.drawing(),
        down: (x, y) => path.pen_down(x, y),
        move: (x, y) => path.pen_move(x, y),
        up: () => {
          penNote = path.pen_up();
          pathCell.dirty = true;
        },
      };
      const fmt = (v, d) => (v == null ? '–' : v.toFixed(d));
      pathCell.afterDraw = readout($('path-readout'), () => {
        const r = JSON.parse(path.readout());
        return (penNote ? `${penNote} · ` : '') +
          `${fmt(r.pathDistance, 2)} m from the path (last 5 s), ${fmt(r.meanPathDistance, 2)} m since the start · ` +
          `${fmt(r.targetDistance, 2)} m behind the target, within 2 ft of it ${fmt(100 * (r.withinReach ?? 0), 0)}% of the time · ` +
          `target at ${r.pathSpeed.toFixed(2)} m/s, a lap in ${(r.pathSeconds / r.rate).toFixed(0)} s · ` +
          `E ${fmt(r.energy, 3)} · foot skate ${fmt(r.skateOverMocap, 2)}× the mocap's · ${path.steps_per_second().toFixed(1)} control steps/s` +
          (r.diverged ? ` · ${r.diverged} reset(s) after a diverged pose` : '');
      });
      window.mvae.path = path;
    }
    if (mazePolicy && targetPolicy) {
      const maze = new wasm.MazeCell(model, clips, mazePolicy, targetPolicy, SEEDS.maze);
      $('maze-above').addEventListener('change', (e) => maze.set_view_from_above(e.target.checked));
      const mazeCell = addCell('maze', $('maze-canvas'), maze, () => ({
        controlStepsPerSecond: maze.steps_per_second(),
        ...JSON.parse(maze.readout()),
      }));
      $('maze-drop').addEventListener('click', () => maze.drop_next_click());
      mazeCell.onClick = (x, y) => maze.click(x, y);
      mazeCell.afterDraw = readout($('maze-readout'), () => {
        const r = JSON.parse(maze.readout());
        return (r.dropping ? 'click inside the maze to drop the character · ' : '') +
          `${r.sectors} sectors in ${r.seconds.toFixed(0)} s this episode` +
          (r.episodes ? ` · ${r.episodes} episode(s) before, ${r.meanSectors.toFixed(0)} sectors each, ${r.endedByWall} ended by a wall` : '') +
          ` · ${maze.steps_per_second().toFixed(1)} control steps/s` + (r.diverged ? ` · ${r.diverged} reset(s) after a diverged pose` : '');
      });
      window.mvae.maze = maze;
    }

    // 10. Mocap playback.
    const player = new wasm.ClipPlayer(clips);
    const select = $('playback-clip');
    clipNames.forEach((n, i) => select.add(new Option(n, i)));
    select.addEventListener('change', () => player.set_clip(Number(select.value)));
    $('playback-follow').addEventListener('change', (e) => player.set_follow(e.target.checked));
    player.reset = () => player.set_clip(Number(select.value));
    addCell('playback', $('playback-canvas'), player, () => ({ frames: player.steps() }));

    slider('speed', (v) => (state.speed = v), {}, (v) => `${v}×`);
    setStatus('ready');
    requestAnimationFrame(frame);
  } catch (err) {
    setStatus('failed to load');
    window.mvaeReportError(err.message ?? err);
  }
}

if (!hasSimd()) {
  // The module would fail to compile and the page would stay at "loading…".
  setStatus('this browser cannot run the page: it needs WebAssembly SIMD (Chrome or Edge 91+, Firefox 89+, Safari 16.4+)');
  state.unsupported = true;
} else {
  // trunk's loader brings the simd128 module; the relaxed one, where it runs, is imported beside it.
  const trunkModule = () => new Promise((resolve) => {
    if (window.wasmBindings) resolve(window.wasmBindings);
    else window.addEventListener('TrunkApplicationStarted', () => resolve(window.wasmBindings));
  });
  loadModule(trunkModule).then((loaded) => {
    state.module = loaded;
    start(loaded.wasm);
  });
}
