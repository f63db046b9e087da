// What every cell of the page shares: its state and status for tests, the error banner, asset
// loading, the cell frame (addCell: input, visibility, fixed-rate stepping) and the animation
// loop. Each cell's own wiring is a module in cells/ beside its Rust cell (src/web/cells/).

export const $ = (id) => document.getElementById(id);
const SIM_HZ = 30;
const MAX_CATCH_UP = 3;
// A frame longer than this (s) is a stall (a background tab, a debugger), not time to catch up.
const MAX_FRAME_S = 0.25;
// Readouts are rewritten at most this often (ms): new text lays out and paints the page again.
const READOUT_MS = 200;
// Fixed seeds: a reload shows the same walks and the same targets.
export const SEEDS = { walk: 1, mpc: 2, target: 3, joystick: 4, variations: 5, path: 6, maze: 7 };
// A touch drag of this many pixels is a full push of a cell's touch stick.
const TOUCH_STICK_PX = 60;

export const state = { loaded: [], lastError: null, paused: false, speed: 1, cells: {} };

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

export function setStatus(text) {
  $('status').textContent = text;
  if (text === 'ready' && $('load-progress')) $('load-progress').hidden = true;
}

/** Fetch a file with a progress readout; errors name the file. */
export async function fetchBytes(url) {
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
    const mb = (b) => (b / 1e6).toFixed(1);
    setStatus(`loading ${url}: ${total ? `${mb(got)} of ${mb(total)} MB` : `${mb(got)} MB`}`);
    const bar = $('load-progress');
    if (bar) {
      bar.hidden = false;
      bar.max = total || got;
      bar.value = got;
    }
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
export function context2d(canvas) {
  fitToScreen(canvas);
  const ctx = canvas.getContext('2d', { alpha: false });
  ctx.fillStyle = getComputedStyle(canvas).backgroundColor;
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  return ctx;
}

/**
 * Where a canvas shows narrower than it is drawn (a phone), it is drawn at the size it shows, so
 * that its 12 px text stays 12 CSS px, and taller than its desktop shape (PHONE_TALLER) where it is
 * under PHONE_WIDTH of it. Never wider than designed (the 1:1 copy on a desktop).
 */
const PHONE_WIDTH = 0.6;
const PHONE_TALLER = 1.5;
const fitted = new Set();
function fitToScreen(canvas) {
  fitted.add(canvas);
  canvas.dataset.width ??= canvas.width;
  canvas.dataset.height ??= canvas.height;
  const [w0, h0] = [Number(canvas.dataset.width), Number(canvas.dataset.height)];
  const w = Math.min(w0, Math.round(canvas.clientWidth || w0));
  const h = Math.round(((h0 * w) / w0) * (w < PHONE_WIDTH * w0 ? PHONE_TALLER : 1));
  if (canvas.width === w && canvas.height === h) return;
  canvas.width = w;
  canvas.height = h;
  const ctx = canvas.getContext('2d', { alpha: false });
  ctx.fillStyle = getComputedStyle(canvas).backgroundColor;
  ctx.fillRect(0, 0, w, h);
}
window.addEventListener('resize', () => {
  fitted.forEach(fitToScreen);
  Object.values(state.cells).forEach((c) => (c.dirty = true));
});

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
export function addCell(name, canvas, sim, extraStatus = () => ({}), alsoShows = []) {
  const ctx = context2d(canvas);
  // stepMs / drawMs: main-thread time spent on the cell (tests/bench/page.mjs reports it per second).
  const cell = { sim, canvas, ctx, acc: 0, steps: 0, stepMs: 0, drawMs: 0, rate: [], slowMotion: null };
  cell.status = () => ({ steps: cell.steps, stepMs: cell.stepMs, drawMs: cell.drawMs, failed: !!cell.failed, slowMotion: cell.slowMotion, ...extraStatus() });
  // The "slow motion" badge over the canvas, shown while the cell simulates below real time.
  const wrap = document.createElement('div');
  wrap.className = 'canvas-wrap';
  canvas.replaceWith(wrap);
  cell.badge = Object.assign(document.createElement('div'), { className: 'slow-badge', hidden: true });
  wrap.append(canvas, cell.badge);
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
  /** Another element drawn from this simulation, which keeps it running while on screen. */
  cell.alsoShows = (el) => observer.observe(el);
  if (typeof sim.bvh === 'function') addBvhDownload(name, canvas, sim);
  state.cells[name] = cell;
  state.focus ??= name;
  return cell;
}

/**
 * A cell's "download BVH" control: its character's last 10, 30 or 60 s as a BVH file in the
 * training data's skeleton (`sim.bvh(seconds)`, the same writer as `trainer generate`), named
 * after the cell and the time.
 */
function addBvhDownload(name, canvas, sim) {
  const controls = canvas.closest('section')?.querySelector('.controls');
  if (!controls) return;
  const seconds = document.createElement('select');
  seconds.id = `${name}-bvh-seconds`;
  seconds.title = 'how much of the motion to download';
  [10, 30, 60].forEach((s) => seconds.add(new Option(`last ${s} s`, s)));
  const button = document.createElement('button');
  button.id = `${name}-bvh`;
  button.textContent = 'download BVH';
  button.addEventListener('click', () => {
    try {
      const text = sim.bvh(Number(seconds.value));
      const stamp = new Date().toISOString().slice(0, 19).replaceAll(':', '-');
      const link = document.createElement('a');
      link.href = URL.createObjectURL(new Blob([text], { type: 'application/octet-stream' }));
      link.download = `mvae-${name}-${stamp}.bvh`;
      link.click();
      setTimeout(() => URL.revokeObjectURL(link.href), 10000);
    } catch (err) {
      window.mvaeReportError(`download BVH (${name}): ${err.message ?? err}`);
    }
  });
  const group = document.createElement('span');
  group.className = 'bvh-download';
  group.append(seconds, button);
  controls.append(group);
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
/** The animation loop of every cell added so far; call once, when they are. */
export function startLoop() {
  last = performance.now();
  requestAnimationFrame(frame);
}

/**
 * A running cell's simulated steps per second over the last RATE_WINDOW_S (`cell.stepsDone`
 * counts them where they are not the page's own steps, as the MPC's control steps), against the
 * 30 Hz asked: below SLOW_MOTION of it the badge says how slow.
 */
const RATE_WINDOW_S = 2;
const SLOW_MOTION = 0.9;
function watchRate(cell, now) {
  const steps = cell.stepsDone?.() ?? cell.steps;
  if (state.paused || !cell.visible) {
    cell.rate = [];
  } else {
    if (steps < (cell.rate.at(-1)?.[1] ?? 0)) cell.rate = []; // a reset
    cell.rate.push([now, steps]);
    while (now - cell.rate[0][0] > RATE_WINDOW_S * 1000) cell.rate.shift();
  }
  const [t0, s0] = cell.rate[0] ?? [now, steps];
  const span = (now - t0) / 1000;
  const factor = span > 0.75 * RATE_WINDOW_S ? (steps - s0) / span / (SIM_HZ * state.speed) : 1;
  cell.slowMotion = factor < SLOW_MOTION ? Number(factor.toFixed(2)) : null;
  const text = cell.slowMotion === null ? '' : `slow motion × ${cell.slowMotion.toFixed(2)}: this machine cannot keep up`;
  if (cell.badge.textContent !== text) {
    cell.badge.textContent = text;
    cell.badge.hidden = !text;
  }
}

function frame(now) {
  const dt = Math.min(MAX_FRAME_S, (now - last) / 1000);
  last = now;
  for (const cell of Object.values(state.cells)) {
    watchRate(cell, now);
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

/** Wire a range input to `onChange`; `range` ({ value, max }) comes from the cell, which clamps to the same. */
export function slider(id, onChange, range = {}, fmt = (v) => v) {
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
export async function loadPolicy(wasm, name, infoEl) {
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
export function readout(el, text) {
  return throttle(READOUT_MS, () => (el.textContent = text()));
}
