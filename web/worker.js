// MPC worker, its own wasm instance and model. Two roles:
// - follower: runs one share of the rollouts for each plan message on its port;
// - leader: keeps an MPC cell of its own and runs the control loop — plan a share itself, ask
//   the followers for theirs over direct MessagePorts (shares sized by each one's measured
//   speed), merge, apply — posting each step to the page. The page's thread draws at display
//   rate and is not on this loop's critical path.
// It runs the build the page runs (simd.js: relaxed SIMD where the browser has it); a leader
// started with `gpu` decodes every rollout on WebGPU (gpu.js) and has no followers.
import { GpuDecoder } from './gpu.js';
import * as msg from './protocol.js';
import { loadModule } from './simd.js';

// Weight of the newest measurement in each planner's running speed (rollouts per ms): a few
// steps adapt the split to a worker that slowed down, one slow step does not swing it.
const SPEED_SMOOTHING = 0.3;
// The leader's own MPC cell; its seed only decides the targets it respawns, which the page's
// cell then takes over through `sync`.
const LEADER_SEED = 3;

/**
 * Split n samples in proportion to each planner's measured speed (rollouts per ms), so that all
 * shares finish together: the worker that shares a core with the page's thread is slower.
 */
function split(n, speeds) {
  const total = speeds.reduce((a, b) => a + b, 0);
  const shares = speeds.map((v) => Math.max(1, Math.floor((n * v) / total)));
  shares[0] = Math.max(1, shares[0] + n - shares.reduce((a, b) => a + b, 0)); // the leader takes the rest
  return shares;
}

let wasm = null;
let model = null;
let gpu = null; // the leader's decoder on WebGPU (gpu.js), where the page asked for it
const fail = (err) => self.postMessage(msg.error(String(err?.message ?? err)));
// The module's panic hook reports through `window.mvaeReportError`, which a worker lacks: here
// it goes to the page as an error message.
self.window = self;
self.mvaeReportError = (message) => fail(message);

function follow(port) {
  port.onmessage = (e) => {
    const m = e.data;
    try {
      const t0 = performance.now();
      const out = wasm.mpc_rollouts(model, m.request, m.n, m.h, m.int16, m.seed);
      port.postMessage(msg.shareDone(m.id, out, performance.now() - t0), [out.buffer]);
    } catch (err) {
      port.postMessage(msg.shareFailed(m.id, String(err?.message ?? err)));
    }
  };
}

/** `maxOwed`: the page's PLANNER_CATCH_UP — beyond it the simulation slows down rather than queueing steps. */
function lead(cell, ports, maxOwed) {
  let owed = 0, busy = false, stale = false, seed = 1, epoch = 0, nextId = 0;
  const speeds = new Array(ports.length + 1).fill(1); // rollouts per ms, smoothed
  const pending = new Map();
  ports.forEach((p) => {
    p.onmessage = (e) => {
      const { id, error, ...share } = e.data;
      const q = pending.get(id);
      pending.delete(id);
      if (error) q.reject(new Error(error));
      else q.resolve(share);
    };
  });
  const share = (port, request, n, h, int16) => new Promise((resolve, reject) => {
    const id = nextId++;
    pending.set(id, { resolve, reject });
    port.postMessage(msg.share({ id, request, n, h, int16, seed: seed++ }));
  });
  // This worker's share: on the GPU (all the samples, f32) or in wasm.
  async function ownShare(request, n, h, int16) {
    const t0 = performance.now();
    if (!gpu) return { out: wasm.mpc_rollouts(model, request, n, h, int16, seed++), ms: performance.now() - t0 };
    const inputs = wasm.mpc_decoder_inputs(model, request, n, h, seed++);
    const velocities = await gpu.rollouts(inputs, n, h);
    return { out: wasm.mpc_score_rollouts(model, request, inputs, velocities, n, h), ms: performance.now() - t0 };
  }
  async function controlStep() {
    busy = true;
    owed -= 1;
    try {
      const request = cell.plan_request();
      const [h, int16] = [cell.horizon(), cell.int16()];
      const counts = split(cell.samples(), speeds);
      const theirs = ports.map((p, i) => share(p, request, counts[i + 1], h, int16));
      const done = [await ownShare(request, counts[0], h, int16), ...(await Promise.all(theirs))];
      done.forEach((d, i) => (speeds[i] = (1 - SPEED_SMOOTHING) * speeds[i] + (SPEED_SMOOTHING * counts[i]) / Math.max(d.ms, 0.1)));
      const shares = done.map((d) => d.out);
      if (stale) {
        // Planned from a state the page has since replaced: plan it again from the new one,
        // unless the sync dropped what was owed.
        if (stale === 'replan') owed += 1;
        stale = false;
      } else {
        cell.apply_rollouts(shares);
        const state = cell.plan_request();
        self.postMessage(msg.step({ epoch, state, reached: cell.reached(), resets: cell.resets(), shares, memory: wasm.wasm_memory_bytes() }), shares.map((s) => s.buffer));
      }
    } catch (err) {
      fail(err);
    }
    busy = false;
    if (owed > 0) controlStep();
  }
  return (m) => {
    if (m.type === 'tick') {
      owed = Math.min(owed + 1, maxOwed);
      if (!busy) controlStep();
    } else if (m.type === 'sync') {
      // The page reset or moved the target or the settings: continue from its state. On a paused
      // page the steps still owed are dropped: planned now, they would move the character while
      // it is paused (after a reset or a click, say).
      epoch = m.epoch;
      if (m.dropOwed) owed = 0;
      stale = busy && (m.dropOwed ? 'drop' : 'replan');
      cell.set_samples(m.samples);
      cell.set_horizon(m.horizon);
      cell.set_int16(m.int16);
      cell.sync(m.state, m.reached, m.resets, []);
    }
  };
}

let handle = null;
self.onmessage = async (e) => {
  const m = e.data;
  try {
    if (m.type === 'init') {
      const loaded = await loadModule(async () => {
        const simd128 = await import('./mvae.js');
        await simd128.default();
        return simd128;
      });
      wasm = loaded.wasm;
      model = new wasm.Model(m.modelBytes);
      if (m.gpu) gpu = await GpuDecoder.create(model.decoder_layers());
      if (m.role === 'leader') handle = lead(new wasm.MpcTargetCell(model, new wasm.Clips(m.clipBytes), LEADER_SEED), m.ports, m.maxOwed);
      else follow(m.port);
      self.postMessage(msg.ready(gpu ? `WebGPU${gpu.software ? ' (software adapter)' : ''}, f32` : loaded.kernel, loaded.fallback));
    } else {
      handle?.(m);
    }
  } catch (err) {
    fail(err);
  }
};
