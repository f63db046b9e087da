// The MPC workers' messages, one definition for both sides: the page (cells/mpc.js `MpcWorkers`),
// the leader worker and its followers (worker.js). Worker 0 leads the control loop; the others
// plan shares of the N rollouts for it over direct MessagePorts.
//
// page → each worker   init   the model (and for the leader the clips, its ports to the followers,
//                             the steps it may owe and whether it decodes on WebGPU)
// worker → page        ready  the build it loaded: `relaxed-simd` or `simd128` (why not relaxed in
//                             `fallback`), or `WebGPU…, f32` for a leader started with `gpu`
// page → leader        tick   one per simulation step (at most `maxOwed` owed: a descheduled
//                             worker catches up)
// page → leader        sync   the page's state after a reset, a new target or new settings (a plan
//                             in flight from an older state is planned again; with `dropOwed`, sent
//                             by a paused page, it and the steps still owed are dropped)
// leader → follower    share  a share of the rollouts (`n` of `h` steps, the page's `request`),
//                             answered `{id, out, ms}` or `{id, error}`
// leader → page        step   after each control step: the new state and the shares planned
//                             (steps of an older epoch are dropped), with the leader's wasm memory
// worker → page        error  a failure, with its message

export const init = ({ role, modelBytes, clipBytes, ports, port, maxOwed, gpu }) => ({ type: 'init', role, modelBytes, clipBytes, ports, port, maxOwed, gpu });
export const ready = (kernel, fallback) => ({ type: 'ready', kernel, fallback });
export const tick = () => ({ type: 'tick' });
export const sync = ({ epoch, state, reached, resets, samples, horizon, int16, dropOwed }) => ({ type: 'sync', epoch, state, reached, resets, samples, horizon, int16, dropOwed });
export const share = ({ id, request, n, h, int16, seed }) => ({ id, request, n, h, int16, seed });
export const shareDone = (id, out, ms) => ({ id, out, ms });
export const shareFailed = (id, error) => ({ id, error });
export const step = ({ epoch, state, reached, resets, shares, memory }) => ({ type: 'step', epoch, state, reached, resets, shares, memory });
export const error = (message) => ({ type: 'error', message });
