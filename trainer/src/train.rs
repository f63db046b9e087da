//! `trainer train-mvae`: β-VAE training with scheduled sampling (paper, Section 3.4).
//!
//! Each mini-batch is a rollout of L = 8 steps from start frames whose next 8 frames are in the same
//! clip. At every step the model reconstructs the next frame; the loss is backpropagated through
//! that step alone and Adam updates. The next condition is the ground truth with probability `p`
//! and the detached prediction otherwise, where `p` is 1 (supervised), then decays linearly per
//! iteration (scheduled sampling), then 0 (autoregressive).

use crate::adam::Adam;
use crate::backprop::{forward_backward, param_entries, Batch, Net, ParamEntry, Shard};
use crate::io::{append_log_row, write_atomic, LogRow};
use anyhow::{bail, Context, Result};
use candle_core::{DType, Device};
use candle_nn::{VarBuilder, VarMap};
use indicatif::{ProgressBar, ProgressStyle};
use mvae::dataset::{Clip, Dataset};
use mvae::model::motion_model::{ModelInfo, CHECKPOINT_FORMAT, FORMAT as MODEL_FORMAT};
use mvae::model::{with_one_hots, DecoderShape, Mvae, MvaeConfig};
use mvae::tensor_file::fnv1a;
use mvae::tensor_file::{TensorFile, TensorFileWriter};
use rand::rngs::SmallRng;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal, Uniform};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::path::PathBuf;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Epochs of the three phases: supervised, scheduled sampling, autoregressive (paper: 20/20/140).
    pub epochs: [usize; 3],
    pub batch_size: usize,
    /// Rollout length L.
    pub rollout: usize,
    pub lr: f32,
    /// Weight of the KL term, both terms summed over their elements (see [`mvae::model::losses`]).
    pub beta: f32,
    pub seed: u64,
    /// Use only this many rollouts per epoch (all valid start frames when `None`).
    pub rollouts_per_epoch: Option<usize>,
    /// Parts the batch is split into for the threads. Results depend on it (the order in which
    /// gradients are added), so a checkpoint keeps it; checkpoints written before it existed were
    /// trained unsplit.
    #[serde(default = "one")]
    pub shards: usize,
    /// Hold out one source clip in this many (with its mirror; 0: none) for the evaluation's
    /// reconstruction error on unseen motion. Which clips is decided by [`held_out`].
    #[serde(default)]
    pub hold_out_every: usize,
    /// Content labels whose clips' rollout starts are drawn this many times as often (e.g. the
    /// run clips, which random walks leave too soon otherwise; docs/mvae-training.md).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub oversample: Vec<(String, usize)>,
}

/// Whether `clip` is held out of training with `hold_out_every = every`: decided by a hash of its
/// name, so a clip and its mirrored copy go together and the choice does not depend on file order.
/// A synthesised clip is held out with any clip it was made from, so no held-out motion is trained on.
pub fn held_out(clip: &Clip, every: usize) -> bool {
    if clip.is_synthetic() {
        return clip.sources.iter().any(|s| held_out_name(s, every));
    }
    held_out_name(&clip.name, every)
}

fn held_out_name(name: &str, every: usize) -> bool {
    let source = name.strip_suffix("_mirror").unwrap_or(name);
    every > 0 && fnv1a(source.bytes()).is_multiple_of(every as u64)
}

/// The rollout start frames of the clips not held out, each clip's repeated by the weight
/// `cfg.oversample` gives its content (1 for the rest); without weights, the order of
/// `Dataset::rollout_starts`.
pub fn training_starts(dataset: &Dataset, cfg: &TrainConfig) -> Vec<usize> {
    let weight = |c: &Clip| cfg.oversample.iter().find(|(k, _)| Some(k.as_str()) == c.content.as_deref()).map_or(1, |(_, w)| *w);
    let most = cfg.oversample.iter().map(|(_, w)| *w).max().unwrap_or(1).max(1);
    (1..=most).flat_map(|w| dataset.rollout_starts(cfg.rollout, |c| !held_out(c, cfg.hold_out_every) && weight(c) >= w)).collect()
}

/// `CONTENT=K` of `--oversample`.
pub fn parse_oversample(s: &str) -> Result<(String, usize), String> {
    let (k, w) = s.split_once('=').ok_or_else(|| format!("`{s}`: expected CONTENT=TIMES, e.g. run=3"))?;
    let w: usize = w.parse().map_err(|_| format!("`{s}`: TIMES must be a whole number"))?;
    if k.is_empty() || w == 0 {
        return Err(format!("`{s}`: needs a content label and TIMES of at least 1"));
    }
    Ok((k.to_string(), w))
}

pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn one() -> usize {
    1
}

/// Shards for a batch on this machine: one per core, each of at least 16 rows.
pub fn default_shards(batch_size: usize) -> usize {
    cores().min(batch_size / 16).max(1)
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            epochs: [20, 20, 140],
            batch_size: 64,
            rollout: 8,
            lr: 1e-4,
            beta: 0.5,
            seed: 1,
            rollouts_per_epoch: Some(30_000),
            shards: default_shards(64),
            hold_out_every: 25,
            oversample: Vec::new(),
        }
    }
}

impl TrainConfig {
    pub fn total_epochs(&self) -> usize {
        self.epochs.iter().sum()
    }
}

/// How a model was trained, kept in its checkpoint and its exported model file (meta `training`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingRecord {
    pub config: TrainConfig,
    pub loss: String,
    pub epochs_done: usize,
    /// Frame-steps trained on: epochs × rollouts × rollout length.
    pub frame_steps: u64,
    /// Mean losses of the last epoch.
    pub final_recon: f32,
    pub final_kl: f32,
    pub dataset: DatasetId,
    /// The trainer's source (`git describe --always --dirty` when it was built).
    pub commit: String,
}

/// Which data a model was trained on: clip count, frame count and a hash of the clip names and frames.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatasetId {
    pub clips: usize,
    pub frames: usize,
    pub hash: String,
}

impl DatasetId {
    pub fn of(d: &Dataset) -> Self {
        let names = d.clips.iter().flat_map(|c| c.name.bytes().chain([0]));
        let h = fnv1a(names.chain(d.frames.iter().flat_map(|v| v.to_le_bytes())));
        Self { clips: d.clips.len(), frames: d.num_frames(), hash: format!("{h:016x}") }
    }
}

/// The loss, in words, for the record.
const LOSS: &str = "squared error summed over pose features + beta * KL summed over latent dimensions, both batch means";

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
    /// Share of the epoch's steps whose next condition was the ground truth (the coin flips).
    pub ground_truth_share: f32,
    pub lr: f32,
    pub frames_per_s: f32,
}

/// Training state: parameters, optimizer and schedule position.
pub struct Trainer {
    pub cfg: TrainConfig,
    pub info: ModelInfo,
    entries: Vec<ParamEntry>,
    params: Vec<f32>,
    pub opt: Adam,
    net: Net,
    shards: Vec<Shard>,
    pool: rayon::ThreadPool,
    /// Next epoch to run.
    pub epoch: usize,
    /// The frames as pose representations, `[N, X]` row-major: normalised features, then (with
    /// motion types) the one-hot of the frame's type.
    frames: Vec<f32>,
    starts: Vec<usize>,
    dataset: DatasetId,
    /// Losses of the last epoch run.
    last: Option<EpochStats>,
}

/// The parameters of the MVAE with the decoder of `shape` (names and shapes as `Mvae::with_shape`
/// declares them, sorted by name) in one
/// flat buffer, initialised like PyTorch's `nn.Linear`, U(−1/√fan_in, 1/√fan_in), from a seeded
/// generator. Weights are `[in, ...]`, so fan_in is dimension 0 of the layer's weight.
pub fn init_params(config: &MvaeConfig, shape: &DecoderShape, seed: u64) -> Result<(Vec<ParamEntry>, Vec<f32>)> {
    let varmap = VarMap::new();
    Mvae::with_shape(config, shape.clone(), VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu))?;
    let (entries, offset) = param_entries(&varmap);
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut params = vec![0f32; offset];
    for e in &entries {
        let layer = e.name.rsplit_once('.').map(|(l, _)| l).unwrap_or("");
        let weight = entries.iter().find(|w| w.name == format!("{layer}.weight")).context("weight of layer")?;
        let k = 1.0 / (weight.shape[0] as f32).sqrt();
        let dist = Uniform::new_inclusive(-k, k)?;
        params[e.range()].iter_mut().for_each(|v| *v = dist.sample(&mut rng));
    }
    Ok((entries, params))
}

/// The same initial parameters as a candle model (for tests and tools that use autograd).
pub fn init_mvae(config: &MvaeConfig, shape: &DecoderShape, seed: u64, dtype: DType) -> Result<(VarMap, Mvae)> {
    let (entries, params) = init_params(config, shape, seed)?;
    let varmap = VarMap::new();
    let mvae = Mvae::with_shape(config, shape.clone(), VarBuilder::from_varmap(&varmap, dtype, &Device::Cpu))?;
    {
        let vars = varmap.data().lock().unwrap();
        for e in &entries {
            let t = candle_core::Tensor::from_slice(&params[e.range()], e.shape.as_slice(), &Device::Cpu)?.to_dtype(dtype)?;
            vars[&e.name].set(&t)?;
        }
    }
    Ok((varmap, mvae))
}

/// Row counts of `shards` near-equal parts of `batch` rows.
fn shard_rows(batch: usize, shards: usize) -> Vec<usize> {
    (0..shards).map(|k| batch / shards + usize::from(k < batch % shards)).collect()
}

impl Trainer {
    pub fn new(dataset: &Dataset, model_cfg: MvaeConfig, cfg: TrainConfig) -> Result<Self> {
        if model_cfg.frame_size != dataset.layout.dim() {
            bail!("model frame size {} does not match the dataset's {}", model_cfg.frame_size, dataset.layout.dim());
        }
        if !model_cfg.motion_types.is_empty() && model_cfg.motion_types != dataset.motion_types.names {
            bail!("the model's motion types {:?} are not the dataset's {:?}", model_cfg.motion_types, dataset.motion_types.names);
        }
        // The flags' bounds, for settings read from a checkpoint too.
        use crate::flags::{MAX_BATCH, MAX_COUNT, MAX_ROLLOUT};
        let within = |v: usize, max: u64| (1..=max as usize).contains(&v);
        if !within(cfg.batch_size, MAX_BATCH)
            || !within(cfg.rollout, MAX_ROLLOUT)
            || cfg.rollouts_per_epoch.is_some_and(|n| !within(n, MAX_COUNT))
        {
            bail!(
                "batch size {} (at most {MAX_BATCH}), rollout length {} (at most {MAX_ROLLOUT}) or rollouts per epoch not within range",
                cfg.batch_size,
                cfg.rollout
            );
        }
        let max = MAX_COUNT as usize;
        if cfg.epochs.iter().any(|&e| e > max) || !(cfg.lr > 0.0 && cfg.lr <= 1.0) || !(cfg.beta >= 0.0 && cfg.beta.is_finite()) {
            bail!("epochs {:?}, learning rate {} or β {} out of range", cfg.epochs, cfg.lr, cfg.beta);
        }
        if cfg.shards == 0 || cfg.shards > cfg.batch_size {
            bail!("shards must be between 1 and the batch size {}, got {}", cfg.batch_size, cfg.shards);
        }
        let shape = DecoderShape::of(&model_cfg);
        let (entries, params) = init_params(&model_cfg, &shape, cfg.seed)?;
        let net = Net::new(&model_cfg, shape, &entries)?;
        let shards = shard_rows(cfg.batch_size, cfg.shards).into_iter().map(|r| Shard::new(&net, r, params.len())).collect();
        let threads = cfg.shards.min(cores());
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
        let mut frames = dataset.frames.clone();
        dataset.norm.normalise(&mut frames);
        let frames = with_one_hots(frames, dataset.layout.dim(), model_cfg.motion_types.len(), |i| dataset.motion_type(i));
        let starts = training_starts(dataset, &cfg);
        if starts.len() < cfg.batch_size {
            bail!("only {} rollout start frames, fewer than one batch of {}", starts.len(), cfg.batch_size);
        }
        let info = ModelInfo { config: model_cfg, layout: dataset.layout, skeleton: dataset.skeleton.clone(), norm: dataset.norm.clone() };
        let opt = Adam::new(params.len());
        Ok(Self {
            cfg,
            info,
            entries,
            params,
            opt,
            net,
            shards,
            pool,
            epoch: 0,
            frames,
            starts,
            dataset: DatasetId::of(dataset),
            last: None,
        })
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

    /// Learning rate at iteration `it` of the whole run: linear decay to zero (paper, Section 3.4).
    pub fn learning_rate(&self, it: usize) -> f32 {
        self.cfg.lr * (1.0 - it as f32 / self.total_iterations() as f32)
    }

    /// Gradient of the loss for `prev` → `cur` with noise `eps` (`[B, ·]` rows) into the shards,
    /// which also keep the predictions. Returns the batch means of the reconstruction and KL terms.
    pub fn compute_gradients(&mut self, prev: &[f32], cur: &[f32], eps: &[f32]) -> (f32, f32) {
        let (f, z, b, beta) = (self.info.config.pose_size(), self.info.config.latent_size, self.cfg.batch_size, self.cfg.beta);
        let (net, params) = (&self.net, &self.params);
        let mut row = 0;
        let parts: Vec<(usize, &mut Shard)> = self
            .shards
            .iter_mut()
            .map(|s| {
                row += s.rows();
                (row - s.rows(), s)
            })
            .collect();
        self.pool.install(|| {
            parts.into_par_iter().for_each(|(at, s)| {
                let n = s.rows();
                let batch = Batch { prev: &prev[at * f..(at + n) * f], cur: &cur[at * f..(at + n) * f], eps: &eps[at * z..(at + n) * z] };
                forward_backward(net, params, s, &batch, b, beta);
            })
        });
        let recon: f64 = self.shards.iter().map(|s| s.recon_sum).sum();
        let kl: f64 = self.shards.iter().map(|s| s.kl_sum).sum();
        ((recon / b as f64) as f32, (kl / b as f64) as f32)
    }

    /// One Adam update with the gradients [`Trainer::compute_gradients`] left in the shards.
    pub fn apply_gradients(&mut self, lr: f32) {
        let grads: Vec<&[f32]> = self.shards.iter().map(|s| s.grad.as_slice()).collect();
        let (opt, params) = (&mut self.opt, &mut self.params);
        self.pool.install(|| opt.step(params, &grads, lr, 1.0));
    }

    /// The predictions of the last [`Trainer::compute_gradients`], `[B, F]`.
    fn copy_predictions(&self, out: &mut [f32]) {
        let mut at = 0;
        for s in &self.shards {
            out[at..at + s.prediction().len()].copy_from_slice(s.prediction());
            at += s.prediction().len();
        }
    }

    fn gather(&self, idx: &[usize], k: usize, out: &mut [f32]) {
        let f = self.info.config.pose_size();
        for (o, &s) in out.chunks_exact_mut(f).zip(idx) {
            o.copy_from_slice(&self.frames[(s + k) * f..(s + k + 1) * f]);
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
        let (b, l, z, f) = (self.cfg.batch_size, self.cfg.rollout, self.info.config.latent_size, self.info.config.pose_size());
        let batches = self.batches_per_epoch();
        let (mut recon_sum, mut kl_sum, mut p, mut lr, mut ground_truth) = (0f64, 0f64, 1.0, self.cfg.lr, 0usize);
        let (mut cond, mut target, mut eps) = (vec![0f32; b * f], vec![0f32; b * f], vec![0f32; b * z]);
        for bi in 0..batches {
            let idx = &order[bi * b..(bi + 1) * b];
            self.gather(idx, 0, &mut cond);
            for k in 0..l {
                let it = (epoch * batches + bi) * l + k;
                lr = self.learning_rate(it);
                p = self.ground_truth_probability(epoch, bi * l + k);
                self.gather(idx, k + 1, &mut target);
                eps.iter_mut().for_each(|e| *e = StandardNormal.sample(&mut rng));
                let (r, kl) = self.compute_gradients(&cond, &target, &eps);
                if !r.is_finite() || !kl.is_finite() {
                    bail!("training diverged at epoch {epoch}, batch {bi}: reconstruction loss {r}, KL {kl}");
                }
                self.apply_gradients(lr);
                recon_sum += r as f64;
                kl_sum += kl as f64;
                if rng.random::<f32>() < p {
                    ground_truth += 1;
                    std::mem::swap(&mut cond, &mut target);
                } else {
                    self.copy_predictions(&mut cond);
                }
            }
            on_batch(bi + 1, batches, (recon_sum / ((bi + 1) * l) as f64) as f32, (kl_sum / ((bi + 1) * l) as f64) as f32);
        }
        self.epoch += 1;
        let n = (batches * l).max(1) as f64;
        let frames_per_s = (batches * l * b) as f32 / t0.elapsed().as_secs_f32();
        let ground_truth_share = (ground_truth as f64 / n) as f32;
        let stats = EpochStats { epoch, recon: (recon_sum / n) as f32, kl: (kl_sum / n) as f32, p, ground_truth_share, lr, frames_per_s };
        self.last = Some(stats);
        Ok(stats)
    }

    /// Milliseconds per training step split into forward + backward (all shards in parallel) and
    /// the Adam update, averaged over `iters` steps on one batch (profiling for `bench-train`).
    pub fn profile_step(&mut self, iters: usize) -> Result<[f64; 2]> {
        let (b, z, f) = (self.cfg.batch_size, self.info.config.latent_size, self.info.config.pose_size());
        let idx = self.starts[..b].to_vec();
        let (mut cond, mut target) = (vec![0f32; b * f], vec![0f32; b * f]);
        self.gather(&idx, 0, &mut cond);
        self.gather(&idx, 1, &mut target);
        let eps = vec![0f32; b * z];
        let mut t = [0f64; 2];
        for _ in 0..iters {
            let t0 = std::time::Instant::now();
            self.compute_gradients(&cond, &target, &eps);
            let t1 = std::time::Instant::now();
            self.apply_gradients(0.0);
            t[0] += (t1 - t0).as_secs_f64();
            t[1] += t1.elapsed().as_secs_f64();
        }
        Ok(t.map(|x| 1e3 * x / iters as f64))
    }

    /// Parameter values by name.
    pub fn parameters(&self) -> Vec<Param> {
        self.entries.iter().map(|e| (e.name.clone(), e.shape.clone(), self.params[e.range()].to_vec())).collect()
    }

    pub fn record(&self) -> TrainingRecord {
        let last = self.last.unwrap_or_default();
        TrainingRecord {
            config: self.cfg.clone(),
            loss: LOSS.into(),
            epochs_done: self.epoch,
            frame_steps: (self.epoch * self.batches_per_epoch() * self.cfg.batch_size * self.cfg.rollout) as u64,
            final_recon: last.recon,
            final_kl: last.kl,
            dataset: self.dataset.clone(),
            commit: env!("TRAINER_COMMIT").into(),
        }
    }

    /// Full checkpoint: model description, all weights, Adam moments and schedule position.
    pub fn checkpoint_bytes(&self) -> Vec<u8> {
        let mut w = TensorFileWriter::default();
        self.info.write(&mut w, CHECKPOINT_FORMAT);
        w.meta_json("training", &self.record());
        w.meta_json("train", &self.cfg).meta("epoch", self.epoch.to_string()).meta("adam_step", self.opt.step.to_string());
        for e in &self.entries {
            let (name, shape, r) = (&e.name, &e.shape, e.range());
            w.f32(name, shape, &self.params[r.clone()]).f32(&format!("adam.m.{name}"), shape, &self.opt.m[r.clone()]).f32(
                &format!("adam.v.{name}"),
                shape,
                &self.opt.v[r],
            );
        }
        w.to_bytes()
    }

    pub fn save_checkpoint(&self, path: &Path) -> Result<()> {
        write_atomic(path, &self.checkpoint_bytes())
    }

    /// Continue from a checkpoint written by [`Trainer::save_checkpoint`] with the same dataset.
    pub fn resume(dataset: &Dataset, path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).with_context(|| format!("reading checkpoint {}", path.display()))?;
        let f = TensorFile::from_bytes(&bytes).with_context(|| format!("checkpoint {}", path.display()))?;
        let named = || format!("checkpoint {}", path.display());
        let info = ModelInfo::read(&f, &[CHECKPOINT_FORMAT]).with_context(named)?;
        let cfg: TrainConfig = f.meta_json("train").with_context(named)?;
        let mut t = Self::new(dataset, info.config.clone(), cfg).with_context(named)?;
        t.epoch = f.meta("epoch").with_context(named)?.parse().with_context(|| format!("{}: epoch", named()))?;
        t.opt.step = f.meta("adam_step").with_context(named)?.parse().with_context(|| format!("{}: adam_step", named()))?;
        if let Ok(r) = f.meta_json::<TrainingRecord>("training") {
            if r.dataset != t.dataset {
                bail!("checkpoint {} was trained on another dataset ({:?}), not this one ({:?})", path.display(), r.dataset, t.dataset);
            }
            t.last =
                Some(EpochStats { epoch: r.epochs_done.saturating_sub(1), recon: r.final_recon, kl: r.final_kl, ..Default::default() });
        }
        for e in t.entries.clone() {
            let r = e.range();
            t.params[r.clone()].copy_from_slice(&f.f32_shaped(&e.name, &e.shape).with_context(named)?.data);
            t.opt.m[r.clone()].copy_from_slice(&f.f32_shaped(&format!("adam.m.{}", e.name), &e.shape).with_context(named)?.data);
            t.opt.v[r].copy_from_slice(&f.f32_shaped(&format!("adam.v.{}", e.name), &e.shape).with_context(named)?.data);
        }
        Ok(t)
    }

    /// The page's model file: decoder weights only (f16 halves the download).
    pub fn export_decoder(&self, half: bool) -> Vec<u8> {
        let params = self.parameters();
        let record = serde_json::to_string(&self.record()).expect("record serialises");
        decoder_file(&self.info, Some(record), params.iter().map(|(n, s, d)| (n.as_str(), s.as_slice(), d.as_slice())), half)
    }
}

/// A model file (`mvae-model/1`) from a model description and named parameters; keeps `decoder.*`.
pub fn decoder_file<'a>(
    info: &ModelInfo,
    record: Option<String>,
    params: impl Iterator<Item = (&'a str, &'a [usize], &'a [f32])>,
    half: bool,
) -> Vec<u8> {
    let mut w = TensorFileWriter::default();
    info.write(&mut w, MODEL_FORMAT);
    if let Some(r) = record {
        w.meta("training", r);
    }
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
    let record = f.meta("training").ok().map(str::to_string);
    Ok(decoder_file(&info, record, names.into_iter().map(|n| (n.as_str(), f.f32s[n].shape.as_slice(), f.f32s[n].data.as_slice())), half))
}

/// The files of a training run, shared by `train-mvae` and `train-policy`.
#[derive(clap::Args)]
pub struct RunFiles {
    /// The training data (`train-policy`: its frames are the start poses).
    #[arg(long)]
    pub dataset: PathBuf,
    /// Checkpoint (weights, optimizer, position); a CSV log and a plot are written beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the page's file here after every epoch or update (e.g. assets/mvae.safetensors).
    #[arg(long)]
    pub export: Option<PathBuf>,
}

/// Command-line arguments of `trainer train-mvae`.
#[derive(clap::Args)]
pub struct TrainMvaeArgs {
    #[command(flatten)]
    pub files: RunFiles,
    /// Epochs of the supervised, scheduled-sampling and autoregressive phases.
    #[arg(long, default_value = "20,20,140", value_delimiter = ',', value_parser = crate::flags::count_or_zero())]
    pub epochs: Vec<usize>,
    #[arg(long, default_value_t = 64, value_parser = crate::flags::count_to(crate::flags::MAX_BATCH))]
    pub batch_size: usize,
    #[arg(long, default_value_t = 8, value_parser = crate::flags::count_to(crate::flags::MAX_ROLLOUT))]
    pub rollout: usize,
    #[arg(long, default_value_t = 1e-4, value_parser = crate::flags::unit)]
    pub lr: f32,
    /// Weight of the KL term, both terms summed over their elements (docs/mvae-training.md: 0.5 measured best).
    #[arg(long, default_value_t = 0.5, value_parser = crate::flags::non_negative)]
    pub beta: f32,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Rollouts per epoch: the paper's data gave 30,000 (its frame count); 0 takes one per valid start frame.
    #[arg(long, default_value_t = 30_000, value_parser = crate::flags::count_or_zero())]
    pub rollouts_per_epoch: usize,
    /// Hold out one source clip in this many, with its mirror, for the evaluation (0: none).
    #[arg(long, default_value_t = 25, value_parser = crate::flags::count_or_zero())]
    pub hold_out_every: usize,
    /// Draw the rollout starts of clips with this content label K times as often (CONTENT=K,
    /// comma-separated, e.g. run=3,transition=2).
    #[arg(long, value_delimiter = ',', value_parser = parse_oversample)]
    pub oversample: Vec<(String, usize)>,
    /// Store the exported decoder in f16.
    #[arg(long)]
    pub f16: bool,
    /// Continue from the checkpoint at --out (same schedule position).
    #[arg(long)]
    pub resume: bool,
}

impl TrainMvaeArgs {
    /// The run's settings, for a new run.
    fn config(&self) -> Result<TrainConfig> {
        let [sup, ramp, auto] = self.epochs[..] else { anyhow::bail!("--epochs takes three numbers: supervised,ramp,autoregressive") };
        if sup + ramp + auto == 0 {
            anyhow::bail!("--epochs 0,0,0 trains nothing: give at least one epoch");
        }
        if self.rollouts_per_epoch > 0 && self.rollouts_per_epoch < self.batch_size {
            anyhow::bail!(
                "--rollouts-per-epoch {} is less than one batch (--batch-size {}): an epoch would have no batch",
                self.rollouts_per_epoch,
                self.batch_size
            );
        }
        Ok(TrainConfig {
            epochs: [sup, ramp, auto],
            batch_size: self.batch_size,
            rollout: self.rollout,
            lr: self.lr,
            beta: self.beta,
            seed: self.seed,
            rollouts_per_epoch: (self.rollouts_per_epoch > 0).then_some(self.rollouts_per_epoch),
            shards: default_shards(self.batch_size),
            hold_out_every: self.hold_out_every,
            oversample: self.oversample.clone(),
        })
    }
}

/// `trainer train-mvae`: a new run or `--resume`, then the epoch loop.
pub fn run(args: TrainMvaeArgs) -> Result<()> {
    let RunFiles { dataset, out, export } = &args.files;
    let outputs: Vec<(&str, &std::path::Path)> =
        [("--out", out.as_path())].into_iter().chain(export.as_deref().map(|e| ("--export", e))).collect();
    crate::io::distinct_outputs(&outputs, &[("--dataset", dataset)])?;
    let data = Dataset::load(dataset).map_err(anyhow::Error::msg)?;
    let mut trainer = if args.resume {
        let t = Trainer::resume(&data, out)?;
        println!("resuming {} at epoch {} of {}", out.display(), t.epoch + 1, t.cfg.total_epochs());
        t
    } else {
        Trainer::new(&data, MvaeConfig::for_dataset(&data), args.config()?)?
    };
    let held: Vec<&mvae::dataset::Clip> = data.clips.iter().filter(|c| held_out(c, trainer.cfg.hold_out_every)).collect();
    println!(
        "holding out {} of {} clips ({} frames) for evaluation",
        held.len(),
        data.clips.len(),
        held.iter().map(|c| c.len()).sum::<usize>()
    );
    train_loop(&mut trainer, out, export.as_deref(), args.f16)?;
    Ok(())
}

/// One line of the MVAE's training log (`<out>.csv`).
#[derive(Serialize, Deserialize)]
struct EpochRow {
    /// Counted from 1.
    epoch: usize,
    recon: f32,
    kl: f32,
    recon_over_kl: f32,
    ground_truth_p: f32,
    lr: f32,
    frames_per_s: f32,
}

impl EpochRow {
    fn of(s: &EpochStats) -> Self {
        Self {
            epoch: s.epoch + 1,
            recon: s.recon,
            kl: s.kl,
            recon_over_kl: s.recon / s.kl,
            ground_truth_p: s.p,
            lr: s.lr,
            frames_per_s: s.frames_per_s,
        }
    }
}

impl LogRow for EpochRow {
    fn number(&self) -> usize {
        self.epoch
    }
}

/// Epoch loop with progress bar, CSV log, loss plot and an atomic checkpoint after every epoch.
fn train_loop(t: &mut Trainer, out: &std::path::Path, export: Option<&std::path::Path>, f16: bool) -> Result<()> {
    let csv = out.with_extension("csv");
    let svg = out.with_extension("loss.svg");
    let total = t.cfg.total_epochs();
    let batches = t.batches_per_epoch();
    let bar = ProgressBar::new((total * batches) as u64);
    bar.set_style(ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {percent}% ETA {eta_precise} {msg}").unwrap());
    bar.set_position((t.epoch * batches) as u64);
    bar.reset_eta();
    while t.epoch < total {
        let epoch = t.epoch;
        let s = t.run_epoch(|b, _, r, k| {
            bar.set_position((epoch * batches + b) as u64);
            bar.set_message(format!("epoch {}/{} recon {r:.4} kl {k:.4}", epoch + 1, total));
            if bar.is_hidden() && b % (batches / 10).max(1) == 0 {
                println!("epoch {}/{total} batch {b}/{batches}: recon {r:.5} kl {k:.5}", epoch + 1);
            }
        })?;
        let log = append_log_row(&csv, EpochRow::of(&s))?;
        t.save_checkpoint(out)?;
        if let Some(e) = export {
            write_atomic(e, &t.export_decoder(f16))?;
        }
        crate::plot::loss_curves(
            &svg,
            "MVAE training",
            &[("reconstruction (MSE)", log.iter().map(|r| r.recon).collect()), ("KL", log.iter().map(|r| r.kl).collect())],
        )
        .context("writing loss plot")?;
        let line = format!(
            "epoch {:>3}/{total}: recon {:.5} kl {:.5} recon/kl {:.2} p {:.2} lr {:.2e} {:.0} frames/s",
            s.epoch + 1,
            s.recon,
            s.kl,
            s.recon / s.kl,
            s.p,
            s.lr,
            s.frames_per_s
        );
        // println on a hidden bar (output not a terminal, e.g. a log file) prints nothing.
        if bar.is_hidden() {
            println!("{line}");
        } else {
            bar.println(line);
        }
    }
    bar.finish_and_clear();
    println!("done: {} epochs, checkpoint {}", total, out.display());
    Ok(())
}
