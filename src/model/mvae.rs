//! The Motion VAE (paper, Section 3): an encoder that compresses a pose transition into a latent
//! `z`, and a mixture-of-experts decoder that predicts the next pose from `z` and the previous pose.
//!
//! The decoder blends its six experts MANN-style, layer by layer. Blending the weights
//! (`Σ g_e W_e) x + Σ g_e b_e` equals blending the outputs `Σ g_e (W_e x + b_e)`, so every layer is
//! one stacked matmul over all experts followed by a gate-weighted sum: batched, no per-sample
//! weight matrices.

use super::shape::{Activation, DecoderShape, Part};
use candle_core::{Module, Result, Tensor, D};
use candle_nn::VarBuilder;
use serde::{Deserialize, Serialize};

/// Model sizes; defaults are the paper's. Stored in every weights file so a file describes itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MvaeConfig {
    /// Pose vector length F.
    pub frame_size: usize,
    pub latent_size: usize,
    pub hidden_size: usize,
    pub num_experts: usize,
    pub gate_hidden_size: usize,
    /// The motion types whose one-hot joins the condition of encoder and decoder (paper,
    /// "Acyclic Motions"), the first the one a character is in unless an action is forced. None
    /// for a model of one kind of motion, whose files leave the field out.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub motion_types: Vec<String>,
}

impl MvaeConfig {
    pub fn paper(frame_size: usize) -> Self {
        Self { frame_size, latent_size: 32, hidden_size: 256, num_experts: 6, gate_hidden_size: 256, motion_types: vec![] }
    }

    /// The paper's sizes for a dataset, with its motion types.
    pub fn for_dataset(d: &crate::dataset::Dataset) -> Self {
        Self { motion_types: d.motion_types.names.clone(), ..Self::paper(d.layout.dim()) }
    }

    /// The width X of the MVAE's pose representation: the F pose features, then in a model with
    /// motion types the one-hot of the frame's type (paper, "Acyclic Motions": "concatenated with
    /// the pose representation to form the new VAE condition"). The decoder is conditioned on
    /// `x_{t−1}` and predicts `x_t`, the type included, so a character stays in an action until
    /// the model itself leaves it; the encoder reads both.
    pub fn pose_size(&self) -> usize {
        self.frame_size + self.motion_types.len()
    }

    /// Sizes a decoder can be built from: none zero, none beyond what fits in memory several
    /// times over (a file asking for more is corrupt or not a model).
    pub fn check(&self) -> std::result::Result<(), String> {
        const MAX_WIDTH: u64 = 65_536;
        const MAX_EXPERTS: u64 = 256;
        // Every other field is a size: each as the file has it, by its name.
        let types = crate::dataset::MotionTypes { names: self.motion_types.clone(), of_frame: vec![] };
        types.check(0)?;
        let fields = serde_json::to_value(self).map_err(|e| e.to_string())?;
        for (name, v) in fields.as_object().into_iter().flatten().filter(|(n, _)| *n != "motion_types") {
            let max = if name == "num_experts" { MAX_EXPERTS } else { MAX_WIDTH };
            if !v.as_u64().is_some_and(|n| (1..=max).contains(&n)) {
                return Err(format!("{name} is {v}, not within 1..={max}"));
            }
        }
        Ok(())
    }
}

/// Write the one-hot of motion type `t` into `out` (a pose representation's type columns).
pub fn fill_one_hot(out: &mut [f32], t: usize) {
    out.iter_mut().enumerate().for_each(|(k, v)| *v = if k == t { 1.0 } else { 0.0 });
}

/// Pose representations ([`MvaeConfig::pose_size`]) of rows of `f` normalised features: each row
/// followed by the one-hot (of `types` types) of `motion_type(row)`; the rows as they are when
/// there are no types.
pub fn with_one_hots(rows: Vec<f32>, f: usize, types: usize, motion_type: impl Fn(usize) -> usize) -> Vec<f32> {
    if types == 0 {
        return rows;
    }
    let x = f + types;
    let mut out = vec![0f32; rows.len() / f * x];
    for (i, (o, r)) in out.chunks_exact_mut(x).zip(rows.chunks_exact(f)).enumerate() {
        o[..f].copy_from_slice(r);
        fill_one_hot(&mut o[f..], motion_type(i));
    }
    out
}

/// Fully connected layer with the weight stored `[in, out]` (so `x · W`, no transpose).
/// The layers declare names and shapes only; the trainer initialises them.
#[derive(Clone, Debug)]
pub struct Dense {
    weight: Tensor,
    bias: Tensor,
}

impl Dense {
    pub fn new(in_dim: usize, out_dim: usize, vb: VarBuilder) -> Result<Self> {
        let weight = vb.get((in_dim, out_dim), "weight")?;
        let bias = vb.get(out_dim, "bias")?;
        Ok(Self { weight, bias })
    }

    /// The weights as plain vectors, for the hand-written kernel.
    pub fn raw(&self) -> Result<RawLayer> {
        raw(&self.weight, &self.bias)
    }
}

impl Module for Dense {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        x.matmul(&self.weight)?.broadcast_add(&self.bias)
    }
}

/// One layer of all experts at once: weight `[in, E, out]`, bias `[E, out]`.
#[derive(Clone, Debug)]
pub struct ExpertLayer {
    weight: Tensor,
    bias: Tensor,
    num_experts: usize,
    out_dim: usize,
}

impl ExpertLayer {
    pub fn new(in_dim: usize, out_dim: usize, num_experts: usize, vb: VarBuilder) -> Result<Self> {
        let weight = vb.get((in_dim, num_experts, out_dim), "weight")?;
        let bias = vb.get((num_experts, out_dim), "bias")?;
        Ok(Self { weight, bias, num_experts, out_dim })
    }

    /// `x`: `[B, in]`, `gate`: `[B, E]` → `[B, out]`.
    pub fn forward(&self, x: &Tensor, gate: &Tensor) -> Result<Tensor> {
        let (b, in_dim) = x.dims2()?;
        let (e, o) = (self.num_experts, self.out_dim);
        let y = x.matmul(&self.weight.reshape((in_dim, e * o))?)?.broadcast_add(&self.bias.reshape(e * o)?)?.reshape((b, e, o))?;
        y.broadcast_mul(&gate.unsqueeze(2)?)?.sum(1)
    }
}

/// Encoder: `[p_{t-1}, p_t]` (pose representations, [`MvaeConfig::pose_size`]) → 256 → 256 (ELU)
/// → heads μ and log σ². The current pose `p_t` is
/// also concatenated to the input of every later layer (as the authors' code does): with the
/// condition pose alone nearly predicting the next one, this keeps `z` informative instead of
/// letting the KL term collapse the posterior.
#[derive(Clone, Debug)]
pub struct Encoder {
    fc1: Dense,
    fc2: Dense,
    mu: Dense,
    logvar: Dense,
}

impl Encoder {
    pub fn new(cfg: &MvaeConfig, vb: VarBuilder) -> Result<Self> {
        let (f, h) = (cfg.pose_size(), cfg.hidden_size);
        Ok(Self {
            fc1: Dense::new(2 * f, h, vb.pp("fc1"))?,
            fc2: Dense::new(f + h, h, vb.pp("fc2"))?,
            mu: Dense::new(f + h, cfg.latent_size, vb.pp("mu"))?,
            logvar: Dense::new(f + h, cfg.latent_size, vb.pp("logvar"))?,
        })
    }

    pub fn forward(&self, prev: &Tensor, cur: &Tensor) -> Result<(Tensor, Tensor)> {
        let h = self.fc1.forward(&Tensor::cat(&[prev, cur], 1)?)?.elu(1.0)?;
        let h = self.fc2.forward(&Tensor::cat(&[cur, &h], 1)?)?.elu(1.0)?;
        let s = Tensor::cat(&[cur, &h], 1)?;
        Ok((self.mu.forward(&s)?, self.logvar.forward(&s)?))
    }
}

/// A layer's weight `[in, ..]` and bias, flattened, for the hand-written kernel (`fast_decoder`).
pub struct RawLayer {
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
    pub in_dim: usize,
}

fn raw(weight: &Tensor, bias: &Tensor) -> Result<RawLayer> {
    Ok(RawLayer { weight: weight.flatten_all()?.to_vec1()?, bias: bias.flatten_all()?.to_vec1()?, in_dim: weight.dim(0)? })
}

/// Mixture-of-experts decoder, built from its [`DecoderShape`].
#[derive(Clone, Debug)]
pub struct Decoder {
    gate: Vec<Dense>,
    experts: Vec<ExpertLayer>,
    pub shape: DecoderShape,
    pub config: MvaeConfig,
}

impl Decoder {
    pub fn new(cfg: &MvaeConfig, vb: VarBuilder) -> Result<Self> {
        Self::with_shape(cfg, DecoderShape::of(cfg), vb)
    }

    /// The decoder of `shape` (the paper's is [`DecoderShape::of`] the config).
    pub fn with_shape(cfg: &MvaeConfig, shape: DecoderShape, vb: VarBuilder) -> Result<Self> {
        shape.check().map_err(candle_core::Error::msg)?;
        let (gvb, evb) = (vb.pp("gate"), vb.pp("experts"));
        let gate = (0..shape.gate.len())
            .map(|k| Dense::new(shape.input_size(&shape.gate, k), shape.gate[k].outputs, gvb.pp(k)))
            .collect::<Result<_>>()?;
        let experts = (0..shape.expert_layers.len())
            .map(|k| {
                let l = &shape.expert_layers[k];
                ExpertLayer::new(shape.input_size(&shape.expert_layers, k), l.outputs, shape.experts, evb.pp(k))
            })
            .collect::<Result<_>>()?;
        Ok(Self { gate, experts, shape, config: cfg.clone() })
    }

    /// Gate layers then expert layers, as plain vectors.
    pub fn raw_layers(&self) -> Result<(Vec<RawLayer>, Vec<RawLayer>)> {
        let gate = self.gate.iter().map(|d| raw(&d.weight, &d.bias)).collect::<Result<_>>()?;
        let experts = self.experts.iter().map(|l| raw(&l.weight, &l.bias)).collect::<Result<_>>()?;
        Ok((gate, experts))
    }

    /// Blending coefficients `[B, E]` for previous pose `[B, F]` and latent `z` `[B, Z]`.
    /// (Arguments are condition first everywhere; the network's inputs are as the shape lists.)
    pub fn gate(&self, prev: &Tensor, z: &Tensor) -> Result<Tensor> {
        let mut h = prev.clone();
        for (l, shape) in self.gate.iter().zip(&self.shape.gate) {
            h = activate(&l.forward(&inputs(&shape.inputs, z, prev, &h)?)?, shape.activation)?;
        }
        Ok(h)
    }

    /// Next pose `[B, F]` (normalised) and the blending coefficients `[B, E]`.
    pub fn forward(&self, prev: &Tensor, z: &Tensor) -> Result<(Tensor, Tensor)> {
        let g = self.gate(prev, z)?;
        let mut h = prev.clone();
        for (l, shape) in self.experts.iter().zip(&self.shape.expert_layers) {
            h = activate(&l.forward(&inputs(&shape.inputs, z, prev, &h)?, &g)?, shape.activation)?;
        }
        Ok((h, g))
    }
}

/// A layer's input: its parts side by side.
fn inputs(parts: &[Part], z: &Tensor, prev: &Tensor, previous: &Tensor) -> Result<Tensor> {
    let parts: Vec<&Tensor> = parts
        .iter()
        .map(|p| match p {
            Part::Latent => z,
            Part::Condition => prev,
            Part::Previous => previous,
        })
        .collect();
    Tensor::cat(&parts, 1)
}

fn activate(x: &Tensor, a: Activation) -> Result<Tensor> {
    match a {
        Activation::Elu => x.elu(1.0),
        Activation::Softmax => candle_nn::ops::softmax(x, D::Minus1),
        Activation::Linear => Ok(x.clone()),
    }
}

/// Encoder and decoder together, for training.
#[derive(Clone, Debug)]
pub struct Mvae {
    pub encoder: Encoder,
    pub decoder: Decoder,
}

/// One training step's outputs.
pub struct MvaeOutput {
    pub prediction: Tensor,
    pub mu: Tensor,
    pub logvar: Tensor,
}

impl Mvae {
    pub fn new(cfg: &MvaeConfig, vb: VarBuilder) -> Result<Self> {
        Self::with_shape(cfg, DecoderShape::of(cfg), vb)
    }

    /// The MVAE with the decoder of `shape`.
    pub fn with_shape(cfg: &MvaeConfig, shape: DecoderShape, vb: VarBuilder) -> Result<Self> {
        Ok(Self { encoder: Encoder::new(cfg, vb.pp("encoder"))?, decoder: Decoder::with_shape(cfg, shape, vb.pp("decoder"))? })
    }

    /// Reconstruct `cur` from `prev` with the reparameterisation `z = μ + σ ε` (`eps` given so runs are reproducible).
    pub fn forward(&self, prev: &Tensor, cur: &Tensor, eps: &Tensor) -> Result<MvaeOutput> {
        let (mu, logvar) = self.encoder.forward(prev, cur)?;
        let z = (&mu + (&logvar * 0.5)?.exp()?.mul(eps)?)?;
        let (prediction, _) = self.decoder.forward(prev, &z)?;
        Ok(MvaeOutput { prediction, mu, logvar })
    }
}

/// β-VAE loss terms in the standard form the paper's β = 0.2 refers to: squared error summed over
/// the pose features and KL to N(0, I) summed over the latent dimensions, both averaged over the
/// batch. (With per-element means instead, β = 0.2 would weigh the KL 255/32 ≈ 8× more; measured:
/// that collapses the posterior, KL ≈ 1e-4 per dimension after three epochs.)
pub fn losses(out: &MvaeOutput, target: &Tensor) -> Result<(Tensor, Tensor)> {
    let b = target.dim(0)? as f64;
    let recon = ((&out.prediction - target)?.sqr()?.sum_all()? / b)?;
    let kl = (((1.0 + &out.logvar)? - out.mu.sqr()? - out.logvar.exp()?)?.sum_all()? * (-0.5 / b))?;
    Ok((recon, kl))
}
