// The page: loads assets, owns the animation loop and the controls of every cell. The
// simulation and drawing live in the wasm module (src/web/); this file only wires the UI.

const $ = (id) => document.getElementById(id);
const SIM_HZ = 30;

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
 * One notebook cell: a canvas with a simulation object from wasm that has
 * step(), draw(ctx, w, h), orbit(dx, dy), zoom(steps) and optional reset().
 * Adding a cell is one call to addCell.
 */
function addCell(name, canvas, sim, extraStatus = () => ({})) {
  const ctx = canvas.getContext('2d');
  const cell = { sim, canvas, ctx, acc: 0, steps: 0, status: () => ({ steps: cell.steps, ...extraStatus() }) };
  let drag = null;
  canvas.addEventListener('pointerdown', (e) => {
    drag = { x: e.clientX, y: e.clientY, moved: false };
    canvas.setPointerCapture(e.pointerId);
    state.focus = name;
  });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
    sim.orbit(dx, dy);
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
  }, { passive: false });
  state.cells[name] = cell;
  state.focus ??= name;
  return cell;
}

function stepCell(cell) {
  cell.sim.step();
  cell.steps += 1;
}

let last = performance.now();
function frame(now) {
  const dt = Math.min(0.25, (now - last) / 1000);
  last = now;
  for (const cell of Object.values(state.cells)) {
    if (!state.paused) {
      // Fixed 30 Hz simulation, drawn at the display rate.
      cell.acc += dt * state.speed * SIM_HZ;
      while (cell.acc >= 1) {
        cell.acc -= 1;
        stepCell(cell);
      }
    }
    cell.sim.draw(cell.ctx, cell.canvas.width, cell.canvas.height);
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

async function start(wasm) {
  try {
    const clips = await fetchBytes('assets/clips.safetensors');
    const player = new wasm.ClipPlayer(clips);
    state.loaded.push('assets/clips.safetensors');
    const select = $('playback-clip');
    player.clip_names().forEach((n, i) => select.add(new Option(n, i)));
    select.addEventListener('change', () => player.set_clip(Number(select.value)));
    $('playback-follow').addEventListener('change', (e) => player.set_follow(e.target.checked));
    player.reset = () => player.set_clip(Number(select.value));
    addCell('playback', $('playback-canvas'), player, () => ({ frames: player.frames_played() }));
    setStatus('ready');
    requestAnimationFrame(frame);
  } catch (err) {
    setStatus('failed to load');
    window.mvaeReportError(err.message ?? err);
  }
}

if (window.wasmBindings) start(window.wasmBindings);
else window.addEventListener('TrunkApplicationStarted', () => start(window.wasmBindings));
