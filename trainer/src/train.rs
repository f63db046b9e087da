//! `trainer train-mvae`: β-VAE training with scheduled sampling (paper, Section 3.4).
//!
//! Each mini-batch is a rollout of L = 8 steps from start frames whose next 8 frames are in the same
//! clip. At every step the model reconstructs the next frame; the loss is backpropagated through
//! that step alone and Adam updates. The next condition is the ground truth with probability `p`
//! and the detached prediction otherwise, where `p` is 1 (supervised), then decays linearly per
//! iteration (scheduled sampling), then 0 (autoregressive).

use crate::adam::Adam;
use crate::io::write_atomic;
use anyhow::{bail, Context, Result};
use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use mvae::dataset::Dataset;
use mvae::model::{losses, Mvae, MvaeConfig};
use mvae::tensor_file::{TensorFile, TensorFileWriter};
use mvae::weights::{ModelInfo, CHECKPOINT_FORMAT, FORMAT as MODEL_FORMAT};
use rand::rngs::SmallRng;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal, Uniform};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Epochs of the three phases: supervised, scheduled sampling, autoregressive (paper: 20/20/140).
    pub epochs: [usize; 3],
    pub batch_size: usize,
    /// Rollout length L.
    pub rollout: usize,
    pub lr: f32,
    pub beta: f32,
    pub seed: u64,
    /// Use only this many rollouts per epoch (all valid start frames when `None`).
    pub rollouts_per_epoch: Option<usize>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self { epochs: [20, 20, 140], batch_size: 64, rollout: 8, lr: 1e-4, beta: 0.2, seed: 1, rollouts_per_epoch: None }
    }
}

impl TrainConfig {
    pub fn total_epochs(&self) -> usize {
        self.epochs.iter().sum()
    }
}

/// A named parameter: name, shape, values.
pub type Param = (String, Vec<usize>, Vec<f32>);

/// Mean losses of one epoch.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpochStats {
    pub epoch: usize,
    pub recon: f32,
    pub kl: f32,
    /// Ground-truth probability at the end of the epoch.
    pub p: f32,
    pub lr: f32,
    pub frames_per_s: f32,
}

/// Training state: model, optimizer and schedule position.
pub struct Trainer {
    pub cfg: TrainConfig,
    pub info: ModelInfo,
    pub varmap: VarMap,
    pub model: Mvae,
    pub opt: Adam,
    names: Vec<String>,
    /// Next epoch to run.
    pub epoch: usize,
    frames: Tensor,
    starts: Vec<usize>,
}

fn sorted_vars(varmap: &VarMap) -> (Vec<String>, Vec<Var>) {
    let data = varmap.data().lock().unwrap();
    let mut names: Vec<String> = data.keys().cloned().collect();
    names.sort();
    let vars = names.iter().map(|n| data[n].clone()).collect();
    (names, vars)
}

impl Trainer {
    pub fn new(dataset: &Dataset, model_cfg: MvaeConfig, cfg: TrainConfig) -> Result<Self> {
        if model_cfg.frame_size != dataset.layout.dim() {
            bail!("model frame size {} does not match the dataset's {}", model_cfg.frame_size, dataset.layout.dim());
        }
        let device = Device::Cpu;
        let varmap = VarMap::new();
        let model = Mvae::new(&model_cfg, VarBuilder::from_varmap(&varmap, DType::F32, &device))?;
        let (names, vars) = sorted_vars(&varmap);
        init_uniform(&names, &vars, cfg.seed)?;
        let mut normalised = dataset.frames.clone();
        dataset.norm.normalise(&mut normalised);
        let frames = Tensor::from_vec(normalised, (dataset.num_frames(), dataset.layout.dim()), &device)?;
        let starts = dataset.rollout_starts(cfg.rollout);
        if starts.len() < cfg.batch_size {
            bail!("only {} rollout start frames, fewer than one batch of {}", starts.len(), cfg.batch_size);
        }
        let info = ModelInfo { config: model_cfg, layout: dataset.layout, skeleton: dataset.skeleton.clone(), norm: dataset.norm.clone() };
        Ok(Self { cfg, info, varmap, model, opt: Adam::new(vars), names, epoch: 0, frames, starts })
    }

    pub fn batches_per_epoch(&self) -> usize {
        self.cfg.rollouts_per_epoch.unwrap_or(self.starts.len()).min(self.starts.len()) / self.cfg.batch_size
    }

    fn total_iterations(&self) -> usize {
        self.cfg.total_epochs() * self.batches_per_epoch() * self.cfg.rollout
    }

    /// Ground-truth probability `p` at iteration `it` of epoch `epoch`.
    pub fn ground_truth_probability(&self, epoch: usize, it_in_epoch: usize) -> f32 {
        let [sup, ramp, _] = self.cfg.epochs;
        if epoch < sup {
            1.0
        } else if epoch < sup + ramp {
            let per = (self.batches_per_epoch() * self.cfg.rollout) as f32;
            let done = (epoch - sup) as f32 * per + it_in_epoch as f32;
            1.0 - done / (ramp as f32 * per)
        } else {
            0.0
        }
    }

    /// Run one epoch; `on_batch(batch, batches, recon, kl)` reports progress.
    pub fn run_epoch(&mut self, mut on_batch: impl FnMut(usize, usize, f32, f32)) -> Result<EpochStats> {
        let t0 = std::time::Instant::now();
        let epoch = self.epoch;
        // The epoch's randomness depends only on (seed, epoch), so a resumed run repeats it exactly.
        let mut rng = SmallRng::seed_from_u64(self.cfg.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ epoch as u64);
        let mut order = self.starts.clone();
        order.shuffle(&mut rng);
        let (b, l, z) = (self.cfg.batch_size, self.cfg.rollout, self.info.config.latent_size);
        let batches = self.batches_per_epoch();
        let total = self.total_iterations() as f32;
        let (mut recon_sum, mut kl_sum, mut p, mut lr) = (0f64, 0f64, 1.0, self.cfg.lr);
        for bi in 0..batches {
            let idx = &order[bi * b..(bi + 1) * b];
            let rows = |k: usize| -> Result<Tensor> {
                let i: Vec<u32> = idx.iter().map(|&s| (s + k) as u32).collect();
                Ok(self.frames.index_select(&Tensor::new(i.as_slice(), &Device::Cpu)?, 0)?)
            };
            let mut cond = rows(0)?;
            for k in 0..l {
                let it = (epoch * batches + bi) * l + k;
                lr = self.cfg.lr * (1.0 - it as f32 / total);
                p = self.ground_truth_probability(epoch, bi * l + k);
                let target = rows(k + 1)?;
                let eps: Vec<f32> = (0..b * z).map(|_| StandardNormal.sample(&mut rng)).collect();
                let eps = Tensor::from_vec(eps, (b, z), &Device::Cpu)?;
                let out = self.model.forward(&cond, &target, &eps)?;
                let (recon, kl) = losses(&out, &target)?;
                let loss = (&recon + (&kl * self.cfg.beta as f64)?)?;
                self.opt.step(&loss.backward()?, lr)?;
                let (r, k) = (recon.to_scalar::<f32>()?, kl.to_scalar::<f32>()?);
                if !r.is_finite() {
                    bail!("training diverged at epoch {epoch}, batch {bi}: reconstruction loss {r}");
                }
                recon_sum += r as f64;
                kl_sum += k as f64;
                cond = if rng.random::<f32>() < p { target } else { out.prediction.detach() };
            }
            on_batch(bi + 1, batches, (recon_sum / ((bi + 1) * l) as f64) as f32, (kl_sum / ((bi + 1) * l) as f64) as f32);
        }
        self.epoch += 1;
        let n = (batches * l).max(1) as f64;
        let frames_per_s = (batches * l * b) as f32 / t0.elapsed().as_secs_f32();
        Ok(EpochStats { epoch, recon: (recon_sum / n) as f32, kl: (kl_sum / n) as f32, p, lr, frames_per_s })
    }

    /// Milliseconds per training step split into forward, backward and Adam update, averaged over
    /// `iters` steps on one batch (profiling for `bench-train`).
    pub fn profile_step(&mut self, iters: usize) -> Result<[f64; 3]> {
        let (b, z) = (self.cfg.batch_size, self.info.config.latent_size);
        let idx: Vec<u32> = self.starts[..b].iter().map(|&s| s as u32).collect();
        let idx = Tensor::new(idx.as_slice(), &Device::Cpu)?;
        let cond = self.frames.index_select(&idx, 0)?;
        let target = self.frames.index_select(&(idx + 1.0)?, 0)?;
        let eps = Tensor::zeros((b, z), DType::F32, &Device::Cpu)?;
        let mut t = [0f64; 3];
        for _ in 0..iters {
            let t0 = std::time::Instant::now();
            let out = self.model.forward(&cond, &target, &eps)?;
            let (recon, kl) = losses(&out, &target)?;
            let loss = (&recon + (&kl * self.cfg.beta as f64)?)?;
            loss.to_scalar::<f32>()?;
            let t1 = std::time::Instant::now();
            let grads = loss.backward()?;
            let t2 = std::time::Instant::now();
            self.opt.step(&grads, 0.0)?;
            let t3 = std::time::Instant::now();
            t[0] += (t1 - t0).as_secs_f64();
            t[1] += (t2 - t1).as_secs_f64();
            t[2] += (t3 - t2).as_secs_f64();
        }
        Ok(t.map(|x| 1e3 * x / iters as f64))
    }

    /// Parameter values by name.
    pub fn parameters(&self) -> Result<Vec<Param>> {
        self.names
            .iter()
            .zip(self.opt.params())
            .map(|(n, v)| Ok((n.clone(), v.dims().to_vec(), v.as_tensor().flatten_all()?.to_vec1::<f32>()?)))
            .collect()
    }

    /// Full checkpoint: model description, all weights, Adam moments and schedule position.
    pub fn checkpoint_bytes(&self) -> Result<Vec<u8>> {
        let mut w = TensorFileWriter::default();
        self.info.write(&mut w, CHECKPOINT_FORMAT);
        w.meta_json("train", &self.cfg).meta("epoch", self.epoch.to_string()).meta("adam_step", self.opt.step.to_string());
        for (i, (name, shape, data)) in self.parameters()?.into_iter().enumerate() {
            let (m, v) = self.opt.moments(i);
            w.f32(&name, &shape, &data).f32(&format!("adam.m.{name}"), &shape, &m).f32(&format!("adam.v.{name}"), &shape, &v);
        }
        Ok(w.to_bytes())
    }

    pub fn save_checkpoint(&self, path: &Path) -> Result<()> {
        write_atomic(path, &self.checkpoint_bytes()?)
    }

    /// Continue from a checkpoint written by [`Trainer::save_checkpoint`] with the same dataset.
    pub fn resume(dataset: &Dataset, path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).with_context(|| format!("reading checkpoint {}", path.display()))?;
        let f = TensorFile::from_bytes(&bytes).with_context(|| format!("checkpoint {}", path.display()))?;
        let info = ModelInfo::read(&f, &[CHECKPOINT_FORMAT])?;
        let cfg: TrainConfig = f.meta_json("train")?;
        let mut t = Self::new(dataset, info.config.clone(), cfg)?;
        t.epoch = f.meta("epoch")?.parse().context("checkpoint epoch")?;
        t.opt.step = f.meta("adam_step")?.parse().context("checkpoint adam_step")?;
        for (i, name) in t.names.clone().iter().enumerate() {
            let var = &t.opt.params()[i];
            let p = f.f32_shaped(name, var.dims())?;
            var.set(&Tensor::from_slice(&p.data, var.dims(), &Device::Cpu)?)?;
            let m = f.f32_shaped(&format!("adam.m.{name}"), var.dims())?.data.clone();
            let v = f.f32_shaped(&format!("adam.v.{name}"), var.dims())?.data.clone();
            t.opt.set_moments(i, m, v);
        }
        Ok(t)
    }

    /// The page's model file: decoder weights only (f16 halves the download).
    pub fn export_decoder(&self, half: bool) -> Result<Vec<u8>> {
        let params = self.parameters()?;
        Ok(decoder_file(&self.info, params.iter().map(|(n, s, d)| (n.as_str(), s.as_slice(), d.as_slice())), half))
    }
}

/// A model file (`mvae-model/1`) from a model description and named parameters; keeps `decoder.*`.
pub fn decoder_file<'a>(info: &ModelInfo, params: impl Iterator<Item = (&'a str, &'a [usize], &'a [f32])>, half: bool) -> Vec<u8> {
    let mut w = TensorFileWriter::default();
    info.write(&mut w, MODEL_FORMAT);
    for (name, shape, data) in params.filter(|(n, _, _)| n.starts_with("decoder.")) {
        if half {
            w.f16(name, shape, data);
        } else {
            w.f32(name, shape, data);
        }
    }
    w.to_bytes()
}

/// The page's model file from a training checkpoint.
pub fn export_checkpoint(bytes: &[u8], half: bool) -> Result<Vec<u8>> {
    let f = TensorFile::from_bytes(bytes)?;
    let info = ModelInfo::read(&f, &[CHECKPOINT_FORMAT])?;
    let mut names: Vec<&String> = f.f32s.keys().collect();
    names.sort();
    Ok(decoder_file(&info, names.into_iter().map(|n| (n.as_str(), f.f32s[n].shape.as_slice(), f.f32s[n].data.as_slice())), half))
}

/// PyTorch `nn.Linear` initialisation, U(−1/√fan_in, 1/√fan_in), from a seeded generator
/// (candle's own initialiser cannot be seeded on the CPU). Weights are `[in, ...]`, so fan_in is
/// dimension 0 of the layer's weight.
fn init_uniform(names: &[String], vars: &[Var], seed: u64) -> Result<()> {
    let mut rng = SmallRng::seed_from_u64(seed);
    for (name, var) in names.iter().zip(vars) {
        let layer = name.rsplit_once('.').map(|(l, _)| l).unwrap_or("");
        let wi = names.iter().position(|n| *n == format!("{layer}.weight")).context("weight of layer")?;
        let fan_in = vars[wi].dims()[0];
        let k = 1.0 / (fan_in as f32).sqrt();
        let dist = Uniform::new_inclusive(-k, k)?;
        let data: Vec<f32> = (0..var.elem_count()).map(|_| dist.sample(&mut rng)).collect();
        var.set(&Tensor::from_vec(data, var.dims(), &Device::Cpu)?)?;
    }
    Ok(())
}
