//! One MVAE training step with the backward pass written out, on flat `f32` buffers.
//!
//! The network is the one `mvae::model::Mvae` defines (same parameter names and shapes, checked
//! when a [`Net`] is built); tests compare its loss and gradients with candle's autograd. Written
//! out, the step needs no graph, no temporaries and only the input gradients that are used: the
//! condition pose and the encoder's inputs are data, so of every layer that reads them only the
//! latent's (or the hidden state's) columns are back-propagated. Every matrix product is one call
//! of the `gemm` crate (AVX-512 where the CPU has it), single-threaded: a batch is split into
//! shards that run on separate threads and whose gradients the optimizer adds in shard order, so
//! the result depends on the number of shards, never on the threads that run them.

use anyhow::{bail, Context, Result};
use mvae::matmul::{column_sums, matmul};
use mvae::model::{Activation, DecoderShape, LayerShape, MvaeConfig, Part};

/// A parameter in the flat buffer.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamEntry {
    pub name: String,
    pub shape: Vec<usize>,
    pub offset: usize,
}

impl ParamEntry {
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn range(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.len()
    }
}

/// The parameters a candle model declared in `varmap`, sorted by name, back to back; returns them
/// and the buffer length.
pub fn param_entries(varmap: &candle_nn::VarMap) -> (Vec<ParamEntry>, usize) {
    let data = varmap.data().lock().unwrap();
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    let mut entries = Vec::new();
    let mut offset = 0;
    for name in names {
        let e = ParamEntry { name: name.clone(), shape: data[name].dims().to_vec(), offset };
        offset += e.len();
        entries.push(e);
    }
    (entries, offset)
}

/// Fully connected layer `y = x·W + b`, `W` `[inp, out]` at `w`, `b` `[out]` at `b`.
#[derive(Clone, Copy, Debug)]
struct Dense {
    w: usize,
    b: usize,
    inp: usize,
    out: usize,
}

/// All experts of one layer: `W` `[inp, E·out]`, `b` `[E·out]`.
#[derive(Clone, Copy, Debug)]
struct Experts {
    w: usize,
    b: usize,
    inp: usize,
    out: usize,
}

/// Parameter offsets of the whole MVAE; the decoder's layers as its [`DecoderShape`] lists them.
#[derive(Clone, Debug)]
pub struct Net {
    pub config: MvaeConfig,
    pub shape: DecoderShape,
    fc1: Dense,
    fc2: Dense,
    mu: Dense,
    logvar: Dense,
    gate: Vec<Dense>,
    experts: Vec<Experts>,
}

impl Net {
    /// Locate every layer in `entries` (as `Mvae::with_shape` names them) and check its shape.
    pub fn new(config: &MvaeConfig, shape: DecoderShape, entries: &[ParamEntry]) -> Result<Self> {
        let (f, z, h, e) = (config.pose_size(), config.latent_size, config.hidden_size, config.num_experts);
        let find = |name: &str, shape: &[usize]| -> Result<usize> {
            let p = entries.iter().find(|p| p.name == name).with_context(|| format!("no parameter {name}"))?;
            if p.shape != shape {
                bail!("parameter {name} has shape {:?}, expected {shape:?}", p.shape);
            }
            Ok(p.offset)
        };
        let dense = |name: &str, inp: usize, out: usize| -> Result<Dense> {
            Ok(Dense { w: find(&format!("{name}.weight"), &[inp, out])?, b: find(&format!("{name}.bias"), &[out])?, inp, out })
        };
        let experts = |name: &str, inp: usize, out: usize| -> Result<Experts> {
            Ok(Experts { w: find(&format!("{name}.weight"), &[inp, e, out])?, b: find(&format!("{name}.bias"), &[e, out])?, inp, out })
        };
        let gate = (0..shape.gate.len())
            .map(|k| dense(&format!("decoder.gate.{k}"), shape.input_size(&shape.gate, k), shape.gate[k].outputs))
            .collect::<Result<_>>()?;
        let experts = (0..shape.expert_layers.len())
            .map(|k| experts(&format!("decoder.experts.{k}"), shape.input_size(&shape.expert_layers, k), shape.expert_layers[k].outputs))
            .collect::<Result<_>>()?;
        Ok(Self {
            config: config.clone(),
            shape,
            fc1: dense("encoder.fc1", 2 * f, h)?,
            fc2: dense("encoder.fc2", f + h, h)?,
            mu: dense("encoder.mu", f + h, z)?,
            logvar: dense("encoder.logvar", f + h, z)?,
            gate,
            experts,
        })
    }
}

/// One shard's activations, gradient buffer and loss sums. Buffers are sized once for `rows`.
pub struct Shard {
    rows: usize,
    /// `[prev | cur]`, `[cur | h1]`, `[cur | h2]`: the encoder layers' inputs.
    enc: [Vec<f32>; 3],
    mu: Vec<f32>,
    logvar: Vec<f32>,
    /// The latent `z` of each row.
    z: Vec<f32>,
    /// Each gate layer's input (its parts side by side) and output; the last output holds the
    /// blending coefficients.
    gate_in: Vec<Vec<f32>>,
    gate_out: Vec<Vec<f32>>,
    /// Each expert layer's input, every expert's output (bias included, before blending:
    /// `[rows, E·out]`) and the blended output (after its activation).
    expert_in: Vec<Vec<f32>>,
    y: Vec<Vec<f32>>,
    expert_out: Vec<Vec<f32>>,
    // Backward scratch.
    dy: Vec<f32>,
    dx: Vec<f32>,
    da: Vec<f32>,
    dprev: Vec<f32>,
    dz: Vec<f32>,
    dcoef: Vec<f32>,
    dlogvar: Vec<f32>,
    /// Gradient of the loss (over the whole batch) with respect to every parameter, from this shard's rows.
    pub grad: Vec<f32>,
    /// Σ squared error and Σ KL over this shard's rows.
    pub recon_sum: f64,
    pub kl_sum: f64,
}

impl Shard {
    pub fn new(net: &Net, rows: usize, num_params: usize) -> Self {
        let (c, s) = (&net.config, &net.shape);
        let (f, z, h, e) = (c.pose_size(), c.latent_size, c.hidden_size, c.num_experts);
        let v = |n: usize| vec![0f32; rows * n];
        let inputs = |stack: &[LayerShape]| (0..stack.len()).map(|k| v(s.input_size(stack, k))).collect::<Vec<_>>();
        let outputs = |stack: &[LayerShape], times: usize| stack.iter().map(|l| v(times * l.outputs)).collect::<Vec<_>>();
        let layers = s.gate.iter().chain(&s.expert_layers);
        let widest_in = (0..s.gate.len())
            .map(|k| s.input_size(&s.gate, k))
            .chain((0..s.expert_layers.len()).map(|k| s.input_size(&s.expert_layers, k)));
        let widest_out = layers.map(|l| l.outputs).max().unwrap_or(0).max(h);
        Self {
            rows,
            enc: [v(2 * f), v(f + h), v(f + h)],
            mu: v(z),
            logvar: v(z),
            z: v(z),
            gate_in: inputs(&s.gate),
            gate_out: outputs(&s.gate, 1),
            expert_in: inputs(&s.expert_layers),
            y: outputs(&s.expert_layers, e),
            expert_out: outputs(&s.expert_layers, 1),
            dy: v(e * widest_out),
            dx: v(widest_in.max().unwrap_or(0)),
            da: v(widest_out),
            dprev: v(widest_out),
            dz: v(z),
            dcoef: v(e),
            dlogvar: v(z),
            grad: vec![0f32; num_params],
            recon_sum: 0.0,
            kl_sum: 0.0,
        }
    }

    pub fn rows(&self) -> usize {
        self.rows
    }
}

impl Shard {
    /// The predicted next pose `[rows, F]` (normalised).
    pub fn prediction(&self) -> &[f32] {
        self.expert_out.last().expect("a decoder has expert layers")
    }
}

/// The rows a shard trains on: condition, target and reparameterisation noise, all row-major
/// (pose representations `[rows, X]`, `MvaeConfig::pose_size`).
pub struct Batch<'a> {
    pub prev: &'a [f32],
    pub cur: &'a [f32],
    pub eps: &'a [f32],
}

/// Forward and backward over one shard: fills `s.prediction`, the loss sums and `s.grad`, the
/// gradient of `recon + β·KL` with both terms summed over features and averaged over `batch_size`
/// rows (the whole batch, of which this shard is a part).
pub fn forward_backward(net: &Net, p: &[f32], s: &mut Shard, batch: &Batch, batch_size: usize, beta: f32) {
    forward(net, p, s, batch);
    backward(net, p, s, batch, 1.0 / batch_size as f32, beta);
}

fn forward(net: &Net, p: &[f32], s: &mut Shard, batch: &Batch) {
    let c = &net.config;
    let (r, f, z, h, e) = (s.rows, c.pose_size(), c.latent_size, c.hidden_size, c.num_experts);
    assert!(batch.prev.len() == r * f && batch.cur.len() == r * f && batch.eps.len() == r * z, "shard rows");
    // Encoder.
    put_columns(&mut s.enc[0], 2 * f, 0, batch.prev, f);
    put_columns(&mut s.enc[0], 2 * f, f, batch.cur, f);
    put_columns(&mut s.enc[1], f + h, 0, batch.cur, f);
    put_columns(&mut s.enc[2], f + h, 0, batch.cur, f);
    let [e0, e1, e2] = &mut s.enc;
    dense_forward(p, &net.fc1, r, e0, 2 * f, e1, f + h, f, true);
    dense_forward(p, &net.fc2, r, e1, f + h, e2, f + h, f, true);
    dense_forward(p, &net.mu, r, e2, f + h, &mut s.mu, z, 0, false);
    dense_forward(p, &net.logvar, r, e2, f + h, &mut s.logvar, z, 0, false);
    let mut kl = 0f64;
    for i in 0..r * z {
        let (mu, lv) = (s.mu[i], s.logvar[i]);
        kl += -0.5 * (1.0 + lv - mu * mu - lv.exp()) as f64;
    }
    // Reparameterisation.
    for k in 0..r * z {
        s.z[k] = s.mu[k] + (0.5 * s.logvar[k]).exp() * batch.eps[k];
    }
    // Gate, then the softmax of its last layer into the blending coefficients.
    let sh = &net.shape;
    for (k, d) in net.gate.iter().enumerate() {
        let (before, rest) = s.gate_out.split_at_mut(k);
        gather(&mut s.gate_in[k], &sh.columns(&sh.gate, k), &s.z, batch.prev, before.last());
        dense_forward(p, d, r, &s.gate_in[k], d.inp, &mut rest[0], d.out, 0, sh.gate[k].activation == Activation::Elu);
    }
    let coef = s.gate_out.last_mut().expect("a gate has layers");
    for row in coef.chunks_exact_mut(e) {
        let m = row.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        let mut sum = 0.0;
        for v in row.iter_mut() {
            *v = (*v - m).exp();
            sum += *v;
        }
        row.iter_mut().for_each(|v| *v /= sum);
    }
    let coef = s.gate_out.last().expect("a gate has layers");
    // Experts: every expert's output, then the blend (and activation) into the layer's output.
    for (l, ex) in net.experts.iter().enumerate() {
        let n = e * ex.out;
        let (before, rest) = s.expert_out.split_at_mut(l);
        let x = &mut s.expert_in[l];
        gather(x, &sh.columns(&sh.expert_layers, l), &s.z, batch.prev, before.last());
        matmul(r, n, ex.inp, &mut s.y[l], n, false, x, ex.inp, false, &p[ex.w..ex.w + ex.inp * n], n, false);
        add_bias(&mut s.y[l], n, &p[ex.b..ex.b + n]);
        let elu_after = sh.expert_layers[l].activation == Activation::Elu;
        for i in 0..r {
            let y = &s.y[l][i * n..(i + 1) * n];
            let o = &mut rest[0][i * ex.out..(i + 1) * ex.out];
            o.fill(0.0);
            for (k, yk) in y.chunks_exact(ex.out).enumerate() {
                let g = coef[i * e + k];
                o.iter_mut().zip(yk).for_each(|(o, y)| *o += g * y);
            }
            if elu_after {
                o.iter_mut().for_each(|v| *v = elu(*v));
            }
        }
    }
    s.recon_sum = s.prediction().iter().zip(batch.cur).map(|(a, b)| ((a - b) * (a - b)) as f64).sum();
    s.kl_sum = kl;
}

fn backward(net: &Net, p: &[f32], s: &mut Shard, batch: &Batch, scale: f32, beta: f32) {
    decoder_backward(net, p, s, batch, scale);
    encoder_backward(net, p, s, batch, scale, beta);
}

/// The decoder's parameter gradients, and the loss's gradient with respect to z in `s.dz`.
fn decoder_backward(net: &Net, p: &[f32], s: &mut Shard, batch: &Batch, scale: f32) {
    let (c, sh) = (&net.config, &net.shape);
    let (r, f, z, e) = (s.rows, c.pose_size(), c.latent_size, c.num_experts);
    let grad = &mut s.grad;
    // d loss / d prediction.
    let prediction = s.expert_out.last().expect("a decoder has expert layers");
    for ((d, a), b) in s.da[..r * f].iter_mut().zip(prediction).zip(batch.cur) {
        *d = 2.0 * scale * (a - b);
    }
    s.dz.fill(0.0);
    let coef = s.gate_out.last().expect("a gate has layers");
    // d loss / d coefficients, summed over the expert layers.
    let dcoef = &mut s.dcoef;
    dcoef.fill(0.0);
    // Experts, last layer first. `s.da` holds the gradient of the layer's output (after its activation's
    // derivative is applied below: of the blend).
    for l in (0..net.experts.len()).rev() {
        let ex = &net.experts[l];
        let n = e * ex.out;
        let (w, x) = (&p[ex.w..ex.w + ex.inp * n], &s.expert_in[l]);
        if sh.expert_layers[l].activation == Activation::Elu {
            elu_backward(&mut s.da[..r * ex.out], &s.expert_out[l]);
        }
        for i in 0..r {
            let da = &s.da[i * ex.out..(i + 1) * ex.out];
            let y = &s.y[l][i * n..(i + 1) * n];
            let dy = &mut s.dy[i * n..(i + 1) * n];
            for k in 0..e {
                let gk = coef[i * e + k];
                let (yk, dyk) = (&y[k * ex.out..(k + 1) * ex.out], &mut dy[k * ex.out..(k + 1) * ex.out]);
                let mut dot = 0.0;
                for ((dyk, yk), da) in dyk.iter_mut().zip(yk).zip(da) {
                    *dyk = gk * da;
                    dot += yk * da;
                }
                dcoef[i * e + k] += dot;
            }
        }
        let dy = &s.dy[..r * n];
        matmul(ex.inp, n, r, &mut grad[ex.w..ex.w + ex.inp * n], n, false, x, ex.inp, true, dy, n, false);
        column_sums(&mut grad[ex.b..ex.b + n], dy, n);
        let cols = sh.columns(&sh.expert_layers, l);
        let (from, width) = gradient_span(&cols);
        matmul(r, width, n, &mut s.dx, width, false, dy, n, false, &w[from * n..(from + width) * n], n, true);
        let prev_out = if l > 0 { sh.expert_layers[l - 1].outputs } else { 0 };
        scatter_input_gradient(&cols, from, width, &s.dx, r, &mut s.dz, z, &mut s.dprev[..r * prev_out]);
        std::mem::swap(&mut s.da, &mut s.dprev);
    }
    // Gate: the softmax, then its layers back to z.
    for i in 0..r {
        let (cf, dc) = (&coef[i * e..(i + 1) * e], &mut dcoef[i * e..(i + 1) * e]);
        let dot: f32 = cf.iter().zip(dc.iter()).map(|(a, b)| a * b).sum();
        dc.iter_mut().zip(cf).for_each(|(d, c)| *d = c * (*d - dot));
    }
    s.da[..r * e].copy_from_slice(dcoef);
    for k in (0..net.gate.len()).rev() {
        let d = &net.gate[k];
        if sh.gate[k].activation == Activation::Elu {
            elu_backward(&mut s.da[..r * d.out], &s.gate_out[k]);
        }
        let cols = sh.columns(&sh.gate, k);
        let (from, width) = gradient_span(&cols);
        dense_backward(p, grad, d, r, &s.gate_in[k], &s.da[..r * d.out], &mut s.dx[..r * width], width, from, false);
        let prev_out = if k > 0 { sh.gate[k - 1].outputs } else { 0 };
        scatter_input_gradient(&cols, from, width, &s.dx, r, &mut s.dz, z, &mut s.dprev[..r * prev_out]);
        std::mem::swap(&mut s.da, &mut s.dprev);
    }
}

/// From `s.dz` through the reparameterisation and the KL term to μ and log σ², then the encoder's
/// parameter gradients.
fn encoder_backward(net: &Net, p: &[f32], s: &mut Shard, batch: &Batch, scale: f32, beta: f32) {
    let c = &net.config;
    let (r, f, z, h) = (s.rows, c.pose_size(), c.latent_size, c.hidden_size);
    let grad = &mut s.grad;
    for k in 0..r * z {
        let (mu, lv) = (s.mu[k], s.logvar[k]);
        let dz = s.dz[k];
        s.dlogvar[k] = dz * 0.5 * (0.5 * lv).exp() * batch.eps[k] + beta * scale * 0.5 * (lv.exp() - 1.0);
        s.dz[k] = dz + beta * scale * mu;
    }
    // Encoder heads, then its two hidden layers; only the hidden columns of each input need a gradient.
    let (dmu, dlv) = (&s.dz, &s.dlogvar);
    let dh = &mut s.da[..r * h];
    dense_backward(p, grad, &net.mu, r, &s.enc[2], dmu, dh, h, f, false);
    dense_backward(p, grad, &net.logvar, r, &s.enc[2], dlv, dh, h, f, true);
    elu_backward_strided(dh, &s.enc[2], f + h, f);
    let dh1 = &mut s.dy[..r * h];
    dense_backward(p, grad, &net.fc2, r, &s.enc[1], dh, dh1, h, f, false);
    elu_backward_strided(dh1, &s.enc[1], f + h, f);
    dense_backward(p, grad, &net.fc1, r, &s.enc[0], dh1, &mut [], 0, 0, false);
}

/// `y[:, col..col+out] = act(x·W + b)` for a dense layer; `x` has row stride `ldx`, `y` `ldy`.
#[allow(clippy::too_many_arguments)]
fn dense_forward(p: &[f32], d: &Dense, r: usize, x: &[f32], ldx: usize, y: &mut [f32], ldy: usize, col: usize, act: bool) {
    matmul(r, d.out, d.inp, &mut y[col..], ldy, false, x, ldx, false, &p[d.w..d.w + d.inp * d.out], d.out, false);
    let b = &p[d.b..d.b + d.out];
    for i in 0..r {
        let o = &mut y[i * ldy + col..i * ldy + col + d.out];
        o.iter_mut().zip(b).for_each(|(o, b)| *o = if act { elu(*o + b) } else { *o + b });
    }
}

/// Parameter gradients of a dense layer from its input `x` and output gradient `dy` (`[r, out]`),
/// and the input gradient of the `cols` input columns from `from` on into `dx` (`[r, cols]`;
/// added to it with `acc`).
#[allow(clippy::too_many_arguments)]
fn dense_backward(
    p: &[f32],
    grad: &mut [f32],
    d: &Dense,
    r: usize,
    x: &[f32],
    dy: &[f32],
    dx: &mut [f32],
    cols: usize,
    from: usize,
    acc: bool,
) {
    let (inp, out) = (d.inp, d.out);
    matmul(inp, out, r, &mut grad[d.w..d.w + inp * out], out, false, x, inp, true, dy, out, false);
    column_sums(&mut grad[d.b..d.b + out], dy, out);
    let w = &p[d.w + from * out..d.w + (from + cols) * out];
    matmul(r, cols, out, dx, cols, acc, dy, out, false, w, out, true);
}

fn elu(x: f32) -> f32 {
    if x > 0.0 {
        x
    } else {
        x.exp_m1()
    }
}

/// ELU's derivative from its output `y`: 1 above zero, `exp(x) = y + 1` below.
fn elu_grad(y: f32) -> f32 {
    if y > 0.0 {
        1.0
    } else {
        y + 1.0
    }
}

fn elu_backward(d: &mut [f32], y: &[f32]) {
    d.iter_mut().zip(y).for_each(|(d, y)| *d *= elu_grad(*y));
}

/// As [`elu_backward`], with the outputs at column `col` of rows of width `ld`.
fn elu_backward_strided(d: &mut [f32], y: &[f32], ld: usize, col: usize) {
    let w = d.len() / (y.len() / ld);
    for (d, y) in d.chunks_exact_mut(w).zip(y.chunks_exact(ld)) {
        elu_backward(d, &y[col..col + w]);
    }
}

/// A decoder layer's input rows: its parts (`columns`) from the latents, the condition and the
/// previous layer's output, side by side.
fn gather(x: &mut [f32], columns: &[(Part, usize, usize)], z: &[f32], cond: &[f32], previous: Option<&Vec<f32>>) {
    let ld = columns.iter().map(|c| c.2).sum();
    for &(part, at, w) in columns {
        let src = match part {
            Part::Latent => z,
            Part::Condition => cond,
            Part::Previous => previous.expect("checked: only a later layer reads the previous one"),
        };
        put_columns(x, ld, at, src, w);
    }
}

/// The input columns whose gradient is needed: from the first to the last part that is not the
/// condition (data). Returns `(from, width)`.
fn gradient_span(columns: &[(Part, usize, usize)]) -> (usize, usize) {
    let needed = columns.iter().filter(|c| c.0 != Part::Condition);
    let from = needed.clone().map(|c| c.1).min().unwrap_or(0);
    let to = needed.map(|c| c.1 + c.2).max().unwrap_or(0);
    (from, to - from)
}

/// A layer's input gradient `dx` (`[r, width]`, columns `from..`) to where it goes: the latent's
/// is added to `dz` (`[r, z]`), the previous layer's output's written to `dprev`
/// (`[r, its width]`, zero when the layer does not read it).
#[allow(clippy::too_many_arguments)]
fn scatter_input_gradient(
    columns: &[(Part, usize, usize)],
    from: usize,
    width: usize,
    dx: &[f32],
    r: usize,
    dz: &mut [f32],
    z: usize,
    dprev: &mut [f32],
) {
    dprev.fill(0.0);
    for &(part, at, w) in columns {
        let col = at.wrapping_sub(from);
        for i in 0..r {
            let src = &dx[i * width..(i + 1) * width];
            match part {
                Part::Latent => dz[i * z..(i + 1) * z].iter_mut().zip(&src[col..col + w]).for_each(|(a, b)| *a += b),
                Part::Previous => dprev[i * w..(i + 1) * w].copy_from_slice(&src[col..col + w]),
                Part::Condition => {}
            }
        }
    }
}

fn put_columns(dst: &mut [f32], ld: usize, col: usize, src: &[f32], w: usize) {
    for (d, s) in dst.chunks_exact_mut(ld).zip(src.chunks_exact(w)) {
        d[col..col + w].copy_from_slice(s);
    }
}

fn add_bias(y: &mut [f32], n: usize, b: &[f32]) {
    for row in y.chunks_exact_mut(n) {
        row.iter_mut().zip(b).for_each(|(y, b)| *y += b);
    }
}
