// MPC worker: its own wasm instance and model; runs one share of the rollouts per message.
import init, * as wasm from './mvae.js';

let model = null;
self.onmessage = async (e) => {
  const m = e.data;
  try {
    if (m.type === 'init') {
      await init({ module_or_path: './mvae_bg.wasm' });
      model = new wasm.Model(m.modelBytes);
      self.postMessage({ type: 'ready' });
    } else if (m.type === 'plan') {
      const out = wasm.mpc_rollouts(model, m.request, m.n, m.h, m.seed);
      self.postMessage({ type: 'share', id: m.id, out }, [out.buffer]);
    }
  } catch (err) {
    self.postMessage({ type: 'error', id: m.id, message: String(err?.message ?? err) });
  }
};
