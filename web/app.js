// The page: loads the module and the assets, then sets up each cell (cells/, one module beside
// each Rust cell in src/web/cells/) on the frame that page.js shares. The simulation and drawing
// live in the wasm module; these files only wire the UI.
import { hasSimd, loadModule } from './simd.js';
import { $, fetchBytes, loadPolicy, setStatus, slider, startLoop, state } from './page.js';
import { setupWalk } from './cells/walk.js';
import { setupMpc } from './cells/mpc.js';
import { setupTarget } from './cells/target.js';
import { setupValue } from './cells/value.js';
import { setupVariations } from './cells/variations.js';
import { setupJoystick } from './cells/joystick.js';
import { setupPath } from './cells/path.js';
import { setupMaze } from './cells/maze.js';
import { setupPlayback } from './cells/playback.js';

/** The policy files; a missing or mismatched one is null, its reason in its cell. */
async function loadPolicies(wasm) {
  const load = (name, infoId) => loadPolicy(wasm, name, $(infoId));
  return {
    target: await load('target', 'target-info'),
    noEnergy: await load('target-noenergy', 'target-info'),
    timed: await load('timed-target', 'value-readout'),
    joystick: await load('joystick', 'joystick-readout'),
    path: await load('path', 'path-readout'),
    maze: await load('maze', 'maze-readout'),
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
    const page = { wasm, model, clips, clipNames: clips.names(), modelBytes, clipBytes };
    const walk = setupWalk(page);
    await setupMpc(page);
    // 3.–8. Learned control: the policies run on this thread (a step is two small networks and
    // one decoder call at batch 1).
    const p = await loadPolicies(wasm);
    if (p.target) {
      const target = setupTarget(page, p.target, p.noEnergy, $('target-info'));
      setupValue(page, target, p.target, p.timed);
      setupVariations(page, p.target);
    }
    if (p.joystick) setupJoystick(page, p.joystick);
    if (p.path) setupPath(page, p.path);
    if (p.maze && p.target) setupMaze(page, p.maze, p.target);
    setupPlayback(page, walk);
    slider('speed', (v) => (state.speed = v), {}, (v) => `${v}×`);
    setStatus('ready');
    startLoop();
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
  // Only the build this browser runs is fetched (trunk builds both and loads neither).
  const simd128 = async () => {
    const wasm = await import('./mvae.js');
    await wasm.default();
    return wasm;
  };
  loadModule(simd128).then((loaded) => {
    state.module = loaded;
    // The bindings the page runs, for the console and the browser test.
    window.wasmBindings = loaded.wasm;
    start(loaded.wasm);
  });
}
