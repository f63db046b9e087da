// The MPC's rollouts with the decoder on WebGPU (issue 15): the same f32 decoder as the wasm
// kernel (src/model/fast_decoder.rs), in two compute shaders, for browsers with a GPU. Only the
// decoding runs here: the latents come from wasm (`mpc_decoder_inputs`) and wasm integrates and
// scores the roots (`mpc_score_rollouts`), so everything but the arithmetic is the wasm planner's.

// The dense kernel: each thread computes 8 rows of one output column (two vec4 accumulators), so
// that every weight it reads serves 8 rows; the workgroup's COLS threads share each TILE of
// inputs of those rows through workgroup memory, one input (8 rows of it) loaded per thread.
const ROWS = 8;
const COLS = 64;
const TILE = COLS;

// A kernel's head: its uniform `p` (u32 fields) at binding 0, then its f32 storage buffers in order.
function kernelHead(params, buffers) {
  const bound = buffers.map(([name, access], i) => `@group(0) @binding(${i + 1}) var<storage, ${access}> ${name}: array<f32>;`);
  return [`struct Params { ${params.map((f) => `${f}: u32`).join(', ')} }`, '@group(0) @binding(0) var<uniform> p: Params;', ...bound].join('\n');
}

const DENSE = /* wgsl */ `
${kernelHead(
  ['rows', 'in_a', 'in_b', 'cols', 'a_offset', 'b_shared', 'elu', 'pad'],
  [['a', 'read'], ['b', 'read'], ['w', 'read'], ['bias', 'read'], ['y', 'read_write']],
)}
const COLS = ${COLS}u;
const TILE = ${TILE}u;
// Input k of the tile for rows 0–3 at 2k, rows 4–7 at 2k + 1.
var<workgroup> x: array<vec4f, ${2 * TILE}>;

// Row r's input i: the row is [a (in_a numbers from a_offset), b (in_b)]; b may be one row
// shared by every row (the first step's pose).
fn input(r: u32, i: u32) -> f32 {
  if (r >= p.rows) { return 0.0; }
  if (i < p.in_a) { return a[p.a_offset + r * p.in_a + i]; }
  let j = i - p.in_a;
  if (j >= p.in_b) { return 0.0; }
  return b[select(r, 0u, p.b_shared == 1u) * p.in_b + j];
}

fn out(r: u32, c: u32, s: f32) {
  if (r >= p.rows) { return; }
  var v = s + bias[c];
  if (p.elu == 1u && v < 0.0) { v = exp(v) - 1.0; }
  y[r * p.cols + c] = v;
}

// y = x · w + bias (w row major [in_a + in_b, cols]), then ELU where asked.
@compute @workgroup_size(${COLS})
fn main(@builtin(workgroup_id) wg: vec3u, @builtin(local_invocation_index) t: u32) {
  let c = wg.x * COLS + t;
  let r0 = wg.y * ${ROWS}u;
  let n = p.in_a + p.in_b;
  var lo = vec4f(0.0);
  var hi = vec4f(0.0);
  for (var i0 = 0u; i0 < n; i0 += TILE) {
    let i = i0 + t;
    x[2u * t] = vec4f(input(r0, i), input(r0 + 1u, i), input(r0 + 2u, i), input(r0 + 3u, i));
    x[2u * t + 1u] = vec4f(input(r0 + 4u, i), input(r0 + 5u, i), input(r0 + 6u, i), input(r0 + 7u, i));
    workgroupBarrier();
    if (c < p.cols) {
      let m = min(TILE, n - i0);
      for (var k = 0u; k < m; k++) {
        let wk = w[(i0 + k) * p.cols + c];
        lo += x[2u * k] * wk;
        hi += x[2u * k + 1u] * wk;
      }
    }
    workgroupBarrier();
  }
  if (c >= p.cols) { return; }
  for (var r = 0u; r < 4u; r++) {
    out(r0 + r, c, lo[r]);
    out(r0 + 4u + r, c, hi[r]);
  }
}`;

const BLEND = /* wgsl */ `
${kernelHead(
  ['rows', 'experts', 'outputs', 'elu', 'vel_offset', 'vel', 'vel_width', 'pad'],
  [['logits', 'read'], ['ys', 'read'], ['out', 'read_write'], ['vel', 'read_write']],
)}

// out[r, o] = Σ_e softmax(logits[r])_e · ys[r, e-th expert's column o], then ELU where asked;
// the last layer also keeps the root velocities (its first vel_width columns) of every step.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3u) {
  let o = id.x;
  let r = id.y;
  if (o >= p.outputs || r >= p.rows) { return; }
  let e = p.experts;
  var m = -3.0e38;
  for (var k = 0u; k < e; k++) { m = max(m, logits[r * e + k]); }
  var s = 0.0;
  var v = 0.0;
  for (var k = 0u; k < e; k++) {
    let g = exp(logits[r * e + k] - m);
    s += g;
    v += g * ys[(r * e + k) * p.outputs + o];
  }
  v = v / s;
  if (p.elu == 1u && v < 0.0) { v = exp(v) - 1.0; }
  out[r * p.outputs + o] = v;
  if (p.vel == 1u && o < p.vel_width) { vel[p.vel_offset + r * p.vel_width + o] = v; }
}`;

/** The browser's WebGPU adapter, or null (no WebGPU, or none offered). */
export async function gpuAdapter() {
  if (!globalThis.navigator?.gpu) return null;
  try {
    return await navigator.gpu.requestAdapter();
  } catch {
    return null;
  }
}

/** A software adapter (SwiftShader, WARP): slower than the wasm planner, never the default. */
export const isSoftware = (adapter) => Boolean(adapter.info?.isFallbackAdapter ?? adapter.isFallbackAdapter);

/**
 * What the dense kernel reads for a layer with these input parts (`Model.decoder_layers()`): its
 * rows are [a, b], a the step's latents or nothing, b the condition, the previous layer's output
 * or nothing. Other layers cannot run here (the page then plans in wasm).
 */
export function inputSources(parts) {
  const latent = parts[0] === 'Latent';
  const rest = parts.slice(latent ? 1 : 0);
  if (rest.length > 1 || rest.some((p) => p === 'Latent')) throw new Error(`WebGPU: a decoder layer reading ${parts.join(', ')} is not supported`);
  return { latent, b: rest[0] ?? null };
}

/** The decoder (`Model.decoder_layers()`) on a WebGPU device, decoding MPC rollouts. */
export class GpuDecoder {
  static async create(decoder) {
    const adapter = await gpuAdapter();
    if (!adapter) throw new Error('WebGPU: no adapter');
    const device = await adapter.requestDevice();
    return new GpuDecoder(device, decoder, isSoftware(adapter));
  }

  constructor(device, decoder, software) {
    this.device = device;
    this.software = software;
    this.error = null;
    device.addEventListener('uncapturederror', (e) => (this.error ??= e.error.message));
    device.lost.then((info) => (this.error ??= `WebGPU device lost: ${info.message}`));
    const { latent, frame, experts, rootVelocity } = decoder;
    this.sizes = { latent, frame, experts, rootVelocity }; // the weights' arrays are not kept
    const upload = (array) => {
      const buf = device.createBuffer({ size: array.byteLength, usage: GPUBufferUsage.STORAGE, mappedAtCreation: true });
      new Float32Array(buf.getMappedRange()).set(array);
      buf.unmap();
      return buf;
    };
    this.layers = decoder.layers.map((l) => {
      const columns = l.bias.length; // an expert layer's: its experts' outputs side by side
      return { ...inputSources(l.parts), stack: l.stack, activation: l.activation, weight: upload(l.weight), bias: upload(l.bias), inputs: l.inputs, columns, outputs: l.stack === 'experts' ? columns / experts : columns };
    });
    const pipeline = (code) => device.createComputePipeline({ layout: 'auto', compute: { module: device.createShaderModule({ code }), entryPoint: 'main' } });
    this.dense = pipeline(DENSE);
    this.blend = pipeline(BLEND);
    this.current = null; // the plan (buffers, bind groups) for the last N and H
  }

  /** Buffers and bind groups for n rollouts of h steps, made when N or H changes. */
  plan(n, h) {
    const key = `${n}x${h}`;
    if (this.current?.key === key) return this.current;
    this.current?.buffers.forEach((buf) => buf.destroy()); // N or H changed: only one plan is kept
    const { device } = this;
    const { latent, frame, experts, rootVelocity: rv } = this.sizes;
    const f32s = (count, usage = 0) => device.createBuffer({ size: 4 * Math.max(1, count), usage: GPUBufferUsage.STORAGE | usage });
    const widest = Math.max(...this.layers.map((l) => l.columns));
    const b = {
      inputs: f32s(frame + h * n * latent, GPUBufferUsage.COPY_DST), // the shared pose, then the latents
      cond: f32s(n * frame),
      logits: f32s(n * experts),
      ys: f32s(n * widest),
      vel: f32s(h * n * rv, GPUBufferUsage.COPY_SRC),
    };
    // Each hidden layer's output (the last gate layer's is `logits`, the last expert layer's `cond`).
    const gate = this.layers.filter((l) => l.stack === 'gate');
    const expertLayers = this.layers.filter((l) => l.stack === 'experts');
    const hidden = [...gate.slice(0, -1), ...expertLayers.slice(0, -1)].map((l) => f32s(n * l.outputs));
    const outs = [...hidden.slice(0, gate.length - 1), b.logits, ...hidden.slice(gate.length - 1), b.cond];
    const read = device.createBuffer({ size: 4 * h * n * rv, usage: GPUBufferUsage.MAP_READ | GPUBufferUsage.COPY_DST });
    const uniforms = [];
    const uniform = (values) => {
      const buf = device.createBuffer({ size: 32, usage: GPUBufferUsage.UNIFORM, mappedAtCreation: true });
      new Uint32Array(buf.getMappedRange()).set(values);
      buf.unmap();
      uniforms.push(buf);
      return buf;
    };
    // One dispatch of `pipeline` over `groups` workgroups, its buffers bound in binding order.
    const dispatch = (pipeline, groups, buffers) => ({
      pipeline,
      groups,
      bind: device.createBindGroup({ layout: pipeline.getBindGroupLayout(0), entries: buffers.map((buffer, i) => ({ binding: i, resource: { buffer } })) }),
    });
    // Layer k's product (`inputSources`: the latents, from `inputs`, then the condition or the
    // previous layer's output), into its output or, for an expert layer, every expert's into `ys`.
    const dense = (k, step, cond, shared) => {
      const l = this.layers[k];
      const [bBuf, bShared] = l.b === 'Condition' ? [cond, shared] : [outs[k - 1] ?? b.inputs, false];
      const inB = l.inputs - (l.latent ? latent : 0);
      const params = uniform([n, l.inputs - inB, inB, l.columns, frame + step * n * latent, bShared ? 1 : 0, l.activation === 'Elu' && l.stack === 'gate' ? 1 : 0, 0]);
      const y = l.stack === 'experts' ? b.ys : outs[k];
      return dispatch(this.dense, [Math.ceil(l.columns / COLS), Math.ceil(n / ROWS)], [params, b.inputs, bBuf, l.weight, l.bias, y]);
    };
    // Expert layer k's blend by the gate's softmax into its output; the last one also keeps the
    // step's root velocities.
    const blend = (k, step) => {
      const l = this.layers[k];
      const last = k + 1 === this.layers.length;
      const params = uniform([n, experts, l.outputs, l.activation === 'Elu' ? 1 : 0, step * n * rv, last ? 1 : 0, rv, 0]);
      return dispatch(this.blend, [Math.ceil(l.outputs / 64), n], [params, b.logits, b.ys, outs[k], b.vel]);
    };
    const passes = [];
    for (let s = 0; s < h; s++) {
      // The condition: the shared pose (at offset 0 of `inputs`, read through binding b) at the
      // first step, each rollout's decoded pose after.
      const [cond, shared] = s === 0 ? [b.inputs, true] : [b.cond, false];
      this.layers.forEach((l, k) => {
        passes.push(dense(k, s, cond, shared));
        if (l.stack === 'experts') passes.push(blend(k, s));
      });
    }
    this.current = { key, b, read, passes, buffers: [...Object.values(b), ...hidden, read, ...uniforms] };
    return this.current;
  }

  /**
   * The normalised root velocities (`h × n × rootVelocity`) of n rollouts of h steps: `inputs` is what
   * `mpc_decoder_inputs` returns (the normalised pose, then the latents `h × n × Z`).
   */
  async rollouts(inputs, n, h) {
    if (this.error) throw new Error(this.error);
    const { device } = this;
    const plan = this.plan(n, h);
    device.queue.writeBuffer(plan.b.inputs, 0, inputs);
    const enc = device.createCommandEncoder();
    const pass = enc.beginComputePass();
    for (const d of plan.passes) {
      pass.setPipeline(d.pipeline);
      pass.setBindGroup(0, d.bind);
      pass.dispatchWorkgroups(...d.groups);
    }
    pass.end();
    enc.copyBufferToBuffer(plan.b.vel, 0, plan.read, 0, 4 * h * n * this.sizes.rootVelocity);
    device.queue.submit([enc.finish()]);
    await plan.read.mapAsync(GPUMapMode.READ);
    const out = new Float32Array(plan.read.getMappedRange().slice(0));
    plan.read.unmap();
    if (this.error) throw new Error(this.error);
    return out;
  }
}
