// The page: loads assets, owns the animation loop and the controls of every cell. The
// simulation and drawing live in the wasm module (src/web/); this file only wires the UI.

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
const SEEDS = { walk: 1, mpc: 2 };

const state = { loaded: [], lastError: null, paused: false, speed: 1, cells: {} };

// Errors from wasm (panic hook) and from here end up in the page, never a blank canvas.
window.mvaeReportError = (msg) => {
  state.lastError = String(msg);
  const e = $('error');
  e.hidden = false;
  e.textContent += state.lastError + '\n';
  console.error(msg);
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
  const cell = { sim, canvas, ctx, acc: 0, steps: 0, status: () => ({ steps: cell.steps, ...extraStatus() }) };
  let drag = null;
  canvas.addEventListener('pointerdown', (e) => {
    drag = { x: e.clientX, y: e.clientY, moved: false };
    cell.dirty = true;
    canvas.setPointerCapture(e.pointerId);
    state.focus = name;
  });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
    sim.orbit(dx, dy);
    cell.dirty = true;
    drag.x = e.clientX;
    drag.y = e.clientY;
  });
  canvas.addEventListener('pointerup', (e) => {
    if (drag && !drag.moved && cell.onClick) {
      const r = canvas.getBoundingClientRect();
      cell.onClick(((e.clientX - r.left) * canvas.width) / r.width, ((e.clientY - r.top) * canvas.height) / r.height);
    }
    drag = null;
  });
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
  cell.sim.step();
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
    if (!state.paused) {
      // Fixed 30 Hz simulation, drawn at the display rate. A slow frame runs at most
      // MAX_CATCH_UP steps: the simulation slows down instead of freezing the page.
      cell.acc = Math.min(cell.acc + dt * state.speed * SIM_HZ, MAX_CATCH_UP);
      while (cell.acc >= 1) {
        cell.acc -= 1;
        stepCell(cell);
      }
    }
    // Frames between simulation steps would repeat the last picture: skip them. The canvas
    // rasterises on this thread, which MPC planning shares with its workers.
    if (!cell.dirty) continue;
    cell.dirty = false;
    if (cell.isShown(cell.canvas)) cell.sim.draw(cell.ctx, cell.canvas.width, cell.canvas.height);
    cell.afterDraw?.(cell.isShown);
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
 */
class MpcWorkers {
  constructor(k, modelBytes, clipBytes, onStep) {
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
          if (ready) window.mvaeReportError(`MPC worker: ${m.message}`);
          else reject(new Error(`MPC worker: ${m.message}`));
        }
      };
      const bytes = { modelBytes: modelBytes.slice() };
      if (i === 0) {
        const ports = channels.map((c) => c.port1);
        w.postMessage({ type: 'init', role: 'leader', ...bytes, clipBytes: clipBytes.slice(), ports, maxOwed: PLANNER_CATCH_UP }, ports);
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
      type: 'sync', epoch: this.epoch, state: mpc.plan_request(), reached: mpc.reached(),
      samples: mpc.samples(), horizon: mpc.horizon(),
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

async function start(wasm) {
  try {
    const [modelBytes, clipBytes] = [await fetchBytes('assets/mvae.safetensors'), await fetchBytes('assets/clips.safetensors')];
    const model = new wasm.Model(modelBytes);
    state.loaded.push('assets/mvae.safetensors');
    const clips = new wasm.Clips(clipBytes);
    state.loaded.push('assets/clips.safetensors');
    $('model-info').textContent = `model: ${model.describe()}`;
    const clipNames = clips.names();

    // 1. Random walk (and 3. gating of one of its characters).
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
    const walkCell = addCell('walk', $('walk-canvas'), walk, () => ({ frames: walk.steps() }), [
      $('walk-plot'),
      $('gating-canvas'),
    ]);
    const plot = context2d($('walk-plot'));
    const gating = context2d($('gating-canvas'));
    walkCell.afterDraw = (shown) => {
      if (shown(plot.canvas)) walk.draw_trajectories(plot, plot.canvas.width, plot.canvas.height);
      if (shown(gating.canvas)) walk.draw_gating(gating, gating.canvas.width, gating.canvas.height);
    };

    // 2. Sampling-based control on the Target task.
    const mpc = new wasm.MpcTargetCell(model, clips, SEEDS.mpc);
    const workersSel = $('mpc-workers');
    const maxWorkers = Math.max(1, Math.min(8, navigator.hardwareConcurrency || 2));
    workersSel.add(new Option('none (main thread)', 0));
    for (let k = 1; k <= maxWorkers; k++) workersSel.add(new Option(String(k), k));
    let pool = null;
    let poolGeneration = 0;
    const setWorkers = async (k) => {
      const generation = ++poolGeneration;
      pool?.terminate();
      pool = null;
      if (k > 0) {
        const p = new MpcWorkers(k, modelBytes, clipBytes, (m) => {
          mpc.sync(m.state, m.reached, m.shares);
          if (state.cells.mpc) state.cells.mpc.dirty = true;
        });
        await p.ready;
        if (generation !== poolGeneration) return p.terminate(); // replaced while starting
        p.sync(mpc);
        pool = p;
      }
    };
    workersSel.value = String(maxWorkers);
    workersSel.addEventListener('change', () => setWorkers(Number(workersSel.value)).catch((e) => window.mvaeReportError(e.message)));
    await setWorkers(maxWorkers);
    slider('mpc-n', (n) => {
      mpc.set_samples(n);
      pool?.sync(mpc);
    }, { value: mpc.samples(), max: wasm.MpcTargetCell.max_samples() });
    slider('mpc-h', (h) => {
      mpc.set_horizon(h);
      pool?.sync(mpc);
    }, { value: mpc.horizon(), max: wasm.MpcTargetCell.max_horizon() });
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
      distance: mpc.distance(),
      target: Array.from(mpc.target()),
      reached: mpc.reached(),
      samples: mpc.samples(),
      horizon: mpc.horizon(),
      workers: pool?.size ?? 0,
      workerKernel: pool?.kernel ?? null,
      workerKernelFallback: pool?.kernelFallback ?? null,
      error: mpc.error() ?? null,
    }));
    mpcCell.onClick = (x, y) => {
      mpc.click(x, y);
      pool?.sync(mpc);
    };
    window.mvae.mpc = mpc; // for tests and the console
    mpcCell.afterDraw = throttle(READOUT_MS, () => {
      $('mpc-readout').textContent =
        `distance ${mpc.distance().toFixed(2)} m · ${mpc.steps_per_second().toFixed(1)} control steps/s · targets reached ${mpc.reached()}` +
        ` · planned on ${pool ? `${pool.size} worker(s), ${pool.kernel}` : 'the main thread'}`;
    });

    // 4. Mocap playback.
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

if (window.wasmBindings) start(window.wasmBindings);
else window.addEventListener('TrunkApplicationStarted', () => start(window.wasmBindings));
