//! PPO (Schulman et al. 2017) for the paper's controllers (§5): `n` characters run one
//! 1200-frame episode per update, then 10 epochs of clipped-surrogate steps on minibatches of
//! 1000, critic by MSE, Adam with a decaying learning rate, gradient norm clipped to 1.
//!
//! Choices where the paper is silent (docs/policies.md): an episode's time limit is not a
//! terminal, its last step bootstraps from the critic's value of the final state (the authors'
//! code zeroes that advantage instead); a character whose pose stops being finite ends its
//! episode as a true terminal and starts a new one. Actions are sampled as `clamp(μ + σε, ±1)` with
//! the log-probability at the clamped action, as the authors do.
//!
//! Both cores: collection runs the characters in independent groups (one per core, each its own
//! decoder calls), the update splits each minibatch into shards whose gradients Adam adds.

use crate::adam::Adam;
use crate::backprop::{param_entries, ParamEntry};
use crate::mlp::{Activations, Mlp};
use anyhow::{bail, Context, Result};
use candle_core::{DType, Device};
use candle_nn::{VarBuilder, VarMap};
use mvae::controller::hierarchy::LowLevel;
use mvae::controller::policy::{ActorCritic, PolicyConfig, PolicyInfo};
use mvae::dataset::Dataset;
use mvae::env::Envs;
use mvae::model::MotionModel;
use mvae::task::EPISODE_FRAMES;
use mvae::task::{Task, FPS};
use mvae::tensor_file::{TensorFile, TensorFileWriter};
use rand::rngs::SmallRng;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub const CHECKPOINT_FORMAT: &str = "mvae-policy-checkpoint/1";
const HALF_LN_TAU: f32 = 0.918_938_5; // ½ ln 2π

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PpoConfig {
    /// Characters simulated in parallel (the paper: 100).
    pub envs: usize,
    /// Frames per episode, one episode per update ([`EPISODE_FRAMES`]; shorter ones for tests).
    pub episode_frames: usize,
    /// Passes over each update's samples, and their minibatch size.
    pub epochs: usize,
    pub minibatch: usize,
    /// PPO's clip ε, the discount and GAE's λ (the paper: 0.2, 0.99, 0.95).
    pub clip: f32,
    pub gamma: f32,
    pub lambda: f32,
    /// Learning rate `max(lr · lr_decay^update, lr_min)` (the paper: 3e-5, 0.99, 1e-5).
    pub lr: f32,
    pub lr_decay: f32,
    pub lr_min: f32,
    pub max_grad_norm: f32,
    /// Hidden widths of the actor and of the critic.
    pub hidden: Vec<usize>,
    pub seed: u64,
    /// Groups of characters collected in parallel, and shards of each minibatch.
    pub groups: usize,
}

impl PpoConfig {
    /// Settings a run can use: counts from 1 (no more than [`crate::flags::MAX_COUNT`]), rates
    /// finite and in range. A checkpoint's settings are checked as the flags are.
    pub fn check(&self) -> Result<(), String> {
        use crate::flags::{MAX_CHARACTERS, MAX_COUNT, MAX_WIDTH};
        let counts = [
            ("envs", self.envs, MAX_CHARACTERS),
            ("episode_frames", self.episode_frames, MAX_COUNT),
            ("epochs", self.epochs, MAX_COUNT),
            ("minibatch", self.minibatch, MAX_COUNT),
            ("groups", self.groups, MAX_CHARACTERS),
        ];
        let hidden = self.hidden.iter().map(|&h| ("hidden", h, MAX_WIDTH));
        if let Some((name, v, max)) = counts.into_iter().chain(hidden).find(|(_, v, max)| *v == 0 || *v as u64 > *max) {
            return Err(format!("PPO setting {name} is {v}, not within 1..={max}"));
        }
        if self.envs < self.groups {
            return Err(format!("{} characters cannot be split into {} groups", self.envs, self.groups));
        }
        let rates = [("lr", self.lr), ("lr_decay", self.lr_decay), ("lr_min", self.lr_min), ("gamma", self.gamma), ("lambda", self.lambda)];
        if let Some((name, v)) = rates.iter().find(|(_, v)| !(*v > 0.0 && *v <= 1.0)) {
            return Err(format!("PPO setting {name} is {v}, not within (0, 1]"));
        }
        if !(self.clip > 0.0 && self.clip.is_finite() && self.max_grad_norm > 0.0 && self.max_grad_norm.is_finite()) {
            return Err(format!("PPO settings clip {} and max_grad_norm {} must be finite and above 0", self.clip, self.max_grad_norm));
        }
        Ok(())
    }
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            envs: 100,
            episode_frames: EPISODE_FRAMES,
            epochs: 10,
            minibatch: 1000,
            clip: 0.2,
            gamma: 0.99,
            lambda: 0.95,
            lr: 3e-5,
            lr_decay: 0.99,
            lr_min: 1e-5,
            max_grad_norm: 1.0,
            hidden: vec![256, 256],
            seed: 16,
            groups: 2,
        }
    }
}

/// The actor, critic and log-std in one flat buffer, named and shaped as `ActorCritic` declares them.
pub struct PolicyNet {
    pub config: PolicyConfig,
    pub entries: Vec<ParamEntry>,
    pub actor: Mlp,
    pub critic: Mlp,
    pub log_std: usize,
    pub num_params: usize,
}

impl PolicyNet {
    pub fn new(config: &PolicyConfig) -> Result<Self> {
        let varmap = VarMap::new();
        ActorCritic::new(config, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu))?;
        let (entries, offset) = param_entries(&varmap);
        let actor = Mlp::new(&entries, "actor", &config.layer_sizes(config.action))?;
        let critic = Mlp::new(&entries, "critic", &config.layer_sizes(1))?;
        let log_std = entries.iter().find(|e| e.name == "log_std").context("no log_std")?.offset;
        Ok(Self { config: config.clone(), entries, actor, critic, log_std, num_params: offset })
    }

    /// Orthogonal weights with the authors' gains (√2 on ReLU layers, 5/3 on the tanh output, 1 on
    /// the value), zero biases, log-std 0 (σ = 1 before the ×4 to z).
    pub fn init(&self, seed: u64) -> Vec<f32> {
        let mut p = vec![0f32; self.num_params];
        let mut rng = SmallRng::seed_from_u64(seed);
        for (net, out_gain) in [(&self.actor, 5.0 / 3.0), (&self.critic, 1.0)] {
            let layers = net.layer_offsets();
            for (i, &(w, inp, out, _)) in layers.iter().enumerate() {
                let gain = if i + 1 < layers.len() { std::f32::consts::SQRT_2 } else { out_gain };
                p[w..w + inp * out].copy_from_slice(&orthogonal(inp, out, gain, &mut rng));
            }
        }
        p
    }

    fn std(&self, p: &[f32]) -> Vec<f32> {
        p[self.log_std..self.log_std + self.config.action].iter().map(|l| l.exp()).collect()
    }
}

/// A `[rows, cols]` matrix with orthonormal columns (or rows, whichever are fewer), times `gain`.
fn orthogonal(rows: usize, cols: usize, gain: f32, rng: &mut SmallRng) -> Vec<f32> {
    let (n, k) = (rows.max(cols), rows.min(cols));
    // k orthonormal vectors of length n by Gram–Schmidt on Gaussian ones (twice, for accuracy).
    let mut v: Vec<Vec<f64>> = Vec::with_capacity(k);
    for _ in 0..k {
        let mut x: Vec<f64> = (0..n).map(|_| rng.sample::<f64, _>(StandardNormal)).collect();
        for _ in 0..2 {
            for u in &v {
                let d: f64 = x.iter().zip(u).map(|(a, b)| a * b).sum();
                x.iter_mut().zip(u).for_each(|(a, b)| *a -= d * b);
            }
        }
        let norm = x.iter().map(|a| a * a).sum::<f64>().sqrt();
        x.iter_mut().for_each(|a| *a /= norm);
        v.push(x);
    }
    let mut m = vec![0f32; rows * cols];
    for (j, u) in v.iter().enumerate() {
        for (i, x) in u.iter().enumerate() {
            let (r, c) = if rows >= cols { (i, j) } else { (j, i) };
            m[r * cols + c] = gain * *x as f32;
        }
    }
    m
}

/// An action `clamp(μ + σε, ±1)` into `a`, and its log-probability at the clamped value (the
/// authors' choice).
pub fn sample_action(mu: &[f32], std: &[f32], rng: &mut SmallRng, a: &mut [f32]) -> f32 {
    for ((a, m), s) in a.iter_mut().zip(mu).zip(std) {
        *a = (m + s * rng.sample::<f32, _>(StandardNormal)).clamp(-1.0, 1.0);
    }
    log_prob(a, mu, std)
}

/// Log-density of `a` under N(μ, σ²) summed over the action's dimensions.
pub fn log_prob(a: &[f32], mu: &[f32], std: &[f32]) -> f32 {
    a.iter().zip(mu).zip(std).map(|((a, m), s)| -0.5 * ((a - m) / s).powi(2) - s.ln() - HALF_LN_TAU).sum()
}

/// Generalised advantage estimates for one character's `rewards` (`values` has one more entry:
/// the state after the last step); `terminal[t]` cuts the episode after step `t`.
pub fn gae(rewards: &[f32], values: &[f32], terminal: &[bool], gamma: f32, lambda: f32) -> Vec<f32> {
    let mut adv = vec![0f32; rewards.len()];
    let mut next = 0.0;
    for t in (0..rewards.len()).rev() {
        let keep = if terminal[t] { 0.0 } else { 1.0 };
        let delta = rewards[t] + gamma * values[t + 1] * keep - values[t];
        next = delta + gamma * lambda * keep * next;
        adv[t] = next;
    }
    adv
}

/// [`gae`] of each of `n` characters whose steps are stored frame major (`rewards[t · n + i]`;
/// `values` one frame longer, its last the state after the last step), and the value targets
/// `advantage + value`, both frame major as well.
pub fn advantages_and_returns(
    rewards: &[f32],
    values: &[f32],
    terminal: &[bool],
    n: usize,
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let steps = rewards.len() / n.max(1);
    assert!(values.len() == (steps + 1) * n && terminal.len() == steps * n, "{n} characters of {steps} steps");
    let (mut advantages, mut returns) = (vec![0f32; n * steps], vec![0f32; n * steps]);
    for i in 0..n {
        let col = |v: &[f32], len: usize| (0..len).map(|t| v[t * n + i]).collect::<Vec<f32>>();
        let (rw, vs) = (col(rewards, steps), col(values, steps + 1));
        let term: Vec<bool> = (0..steps).map(|t| terminal[t * n + i]).collect();
        let adv = gae(&rw, &vs, &term, gamma, lambda);
        for t in 0..steps {
            advantages[t * n + i] = adv[t];
            returns[t * n + i] = adv[t] + vs[t];
        }
    }
    (advantages, returns)
}

/// Samples of one update, row per (character, frame).
#[derive(Default)]
pub struct Rollout {
    /// Per row: the observation, the action taken and its log-probability, GAE's advantage and return.
    pub obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub log_probs: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    /// Σ reward over all characters and frames, successes (targets reached, …), divergences.
    pub reward_sum: f64,
    pub successes: usize,
    pub diverged: usize,
    pub rows: usize,
}

/// Loss sums over a minibatch shard, for the log.
#[derive(Clone, Copy, Debug, Default)]
pub struct LossSums {
    pub policy: f64,
    pub value: f64,
    pub clipped: usize,
    pub approx_kl: f64,
    /// Minibatch steps dropped because their gradient was not finite.
    pub skipped: usize,
}

/// One minibatch shard's gradient buffer and scratch.
pub struct GradShard {
    pub grad: Vec<f32>,
    actor: Activations,
    critic: Activations,
    pub sums: LossSums,
}

impl GradShard {
    pub fn new(net: &PolicyNet) -> Self {
        Self { grad: vec![0.0; net.num_params], actor: Activations::default(), critic: Activations::default(), sums: LossSums::default() }
    }
}

/// A minibatch shard's rows.
pub struct Batch<'a> {
    pub obs: &'a [f32],
    pub actions: &'a [f32],
    pub log_probs: &'a [f32],
    pub advantages: &'a [f32],
    pub returns: &'a [f32],
}

/// Gradient of (clipped surrogate + value MSE), both means over the whole minibatch of
/// `batch_size` rows, from this shard's rows; overwrites `s.grad`.
pub fn ppo_gradient(net: &PolicyNet, p: &[f32], s: &mut GradShard, b: &Batch, batch_size: usize, clip: f32) {
    let (a_dim, rows) = (net.config.action, b.log_probs.len());
    let scale = 1.0 / batch_size as f32;
    let std = net.std(p);
    net.actor.forward(p, b.obs, rows, &mut s.actor);
    net.critic.forward(p, b.obs, rows, &mut s.critic);
    let mut dmu = vec![0f32; rows * a_dim];
    let mut dlog_std = vec![0f32; a_dim];
    s.sums = LossSums::default();
    for i in 0..rows {
        let out = &s.actor.output()[i * a_dim..(i + 1) * a_dim];
        let mu: Vec<f32> = out.iter().map(|x| x.tanh()).collect();
        let a = &b.actions[i * a_dim..(i + 1) * a_dim];
        let logp = log_prob(a, &mu, &std);
        let ratio = (logp - b.log_probs[i]).exp();
        let adv = b.advantages[i];
        let clipped = ratio.clamp(1.0 - clip, 1.0 + clip);
        s.sums.policy -= (ratio * adv).min(clipped * adv) as f64;
        s.sums.approx_kl += (b.log_probs[i] - logp) as f64;
        // The min takes the clipped term, whose gradient is 0, when the ratio left the band on the side the advantage rewards.
        let cut = (adv > 0.0 && ratio > 1.0 + clip) || (adv < 0.0 && ratio < 1.0 - clip);
        s.sums.clipped += usize::from(cut);
        let dlogp = if cut { 0.0 } else { -ratio * adv * scale };
        for k in 0..a_dim {
            let z = (a[k] - mu[k]) / std[k];
            // d logp/dμ = (a − μ)/σ², through tanh: (1 − μ²); d logp/d log σ = z² − 1.
            dmu[i * a_dim + k] = dlogp * z / std[k] * (1.0 - mu[k] * mu[k]);
            dlog_std[k] += dlogp * (z * z - 1.0);
        }
    }
    net.actor.backward(p, &mut s.grad, b.obs, rows, &mut s.actor, &dmu);
    let v = s.critic.output();
    let dv: Vec<f32> = (0..rows).map(|i| 2.0 * (v[i] - b.returns[i]) * scale).collect();
    s.sums.value = (0..rows).map(|i| ((v[i] - b.returns[i]) as f64).powi(2)).sum();
    net.critic.backward(p, &mut s.grad, b.obs, rows, &mut s.critic, &dv);
    s.grad[net.log_std..net.log_std + a_dim].copy_from_slice(&dlog_std);
}

/// Statistics of one update, logged per line of the CSV.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct UpdateStats {
    pub update: usize,
    pub frames: u64,
    /// Mean over characters of the episode's summed reward.
    pub episode_return: f32,
    /// Successes (targets reached, frames on heading) per character per minute.
    pub successes_per_minute: f32,
    pub policy_loss: f32,
    pub value_loss: f32,
    pub clip_fraction: f32,
    pub approx_kl: f32,
    pub mean_std: f32,
    pub lr: f32,
    pub diverged: usize,
    /// Minibatch steps dropped for a non-finite gradient.
    pub skipped_steps: usize,
    pub collect_s: f32,
    pub update_s: f32,
    pub frames_per_s: f32,
}

/// PPO state: parameters, optimizer, position.
pub struct Ppo {
    pub cfg: PpoConfig,
    pub net: PolicyNet,
    pub params: Vec<f32>,
    pub opt: Adam,
    pub update: usize,
    pub frames: u64,
    pool: rayon::ThreadPool,
}

impl Ppo {
    pub fn new(policy: PolicyConfig, cfg: PpoConfig) -> Result<Self> {
        cfg.check().map_err(anyhow::Error::msg)?;
        policy.check().map_err(anyhow::Error::msg)?;
        let net = PolicyNet::new(&policy)?;
        let params = net.init(cfg.seed);
        let mut opt = Adam::new(net.num_params);
        opt.eps = 1e-5;
        let pool = rayon::ThreadPoolBuilder::new().num_threads(cfg.groups.min(crate::train::cores())).build()?;
        Ok(Self { cfg, net, params, opt, update: 0, frames: 0, pool })
    }

    pub fn learning_rate(&self) -> f32 {
        (self.cfg.lr * self.cfg.lr_decay.powi(self.update as i32)).max(self.cfg.lr_min)
    }

    /// One group of characters for one episode: its samples, advantages and returns.
    fn collect_group<T: Task>(
        &self,
        model: &MotionModel,
        data: &Dataset,
        task: &T,
        low_level: Option<&LowLevel>,
        n: usize,
        seed: u64,
    ) -> Rollout {
        let (net, p, cfg) = (&self.net, &self.params[..], &self.cfg);
        let mut envs = Envs::new(model, data, task.clone(), low_level.cloned(), n, seed);
        let mut rng = SmallRng::seed_from_u64(seed ^ 0x5eed);
        let (o, a_dim) = (Envs::<T>::observation_size(model), net.config.action);
        let std = net.std(p);
        let steps = cfg.episode_frames;
        let mut r = Rollout { rows: n * steps, ..Default::default() };
        r.obs.reserve(n * steps * o);
        let (mut values, mut rewards, mut terminal) = (vec![0f32; (steps + 1) * n], vec![0f32; steps * n], vec![false; steps * n]);
        let (mut acts, mut vacts, mut obs) = (Activations::default(), Activations::default(), Vec::new());
        for t in 0..=steps {
            envs.observe(&mut obs);
            net.critic.forward(p, &obs, n, &mut vacts);
            values[t * n..(t + 1) * n].copy_from_slice(vacts.output());
            if t == steps {
                break;
            }
            net.actor.forward(p, &obs, n, &mut acts);
            let mut action = vec![0f32; n * a_dim];
            for i in 0..n {
                let mu: Vec<f32> = acts.output()[i * a_dim..(i + 1) * a_dim].iter().map(|x| x.tanh()).collect();
                r.log_probs.push(sample_action(&mu, &std, &mut rng, &mut action[i * a_dim..(i + 1) * a_dim]));
            }
            r.obs.extend_from_slice(&obs);
            r.actions.extend_from_slice(&action);
            let s = envs.step(model, data, &action);
            rewards[t * n..(t + 1) * n].copy_from_slice(&s.rewards);
            terminal[t * n..(t + 1) * n].copy_from_slice(&s.terminal);
        }
        r.reward_sum = rewards.iter().map(|&x| x as f64).sum();
        r.successes = envs.tasks.iter().map(|t| t.successes()).sum();
        r.diverged = envs.diverged;
        (r.advantages, r.returns) = advantages_and_returns(&rewards, &values, &terminal, n, cfg.gamma, cfg.lambda);
        r
    }

    /// Collect one episode of every character with the current policy.
    pub fn collect<T: Task + Send + Sync>(&self, model: &MotionModel, data: &Dataset, task: &T, low_level: Option<&LowLevel>) -> Rollout {
        let g = self.cfg.groups;
        let sizes: Vec<usize> = (0..g).map(|k| self.cfg.envs / g + usize::from(k < self.cfg.envs % g)).collect();
        let seed = self.cfg.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ self.update as u64;
        let parts: Vec<Rollout> = self.pool.install(|| {
            sizes
                .par_iter()
                .enumerate()
                .map(|(k, &n)| self.collect_group(model, data, task, low_level, n, seed ^ ((k as u64) << 32)))
                .collect()
        });
        let mut r = join_parts!(parts => Rollout {
            concat: [obs, actions, log_probs, advantages, returns],
            sum: [reward_sum, successes, diverged, rows],
        });
        // Advantages normalised over the whole rollout.
        let n = r.advantages.len() as f64;
        let mean = r.advantages.iter().map(|&a| a as f64).sum::<f64>() / n;
        let sd = (r.advantages.iter().map(|&a| (a as f64 - mean).powi(2)).sum::<f64>() / n).sqrt();
        r.advantages.iter_mut().for_each(|a| *a = ((*a as f64 - mean) / (sd + 1e-5)) as f32);
        r
    }

    /// `epochs` passes of minibatch steps over the rollout; returns mean losses per sample.
    pub fn optimise(&mut self, r: &Rollout) -> LossSums {
        let (o, a_dim, mb) = (self.net.config.observation, self.net.config.action, self.cfg.minibatch.min(r.rows));
        let lr = self.learning_rate();
        let mut rng = SmallRng::seed_from_u64(self.cfg.seed ^ (self.update as u64) << 20);
        let g = self.cfg.groups;
        let mut shards: Vec<GradShard> = (0..g).map(|_| GradShard::new(&self.net)).collect();
        let mut total = LossSums::default();
        let mut order: Vec<usize> = (0..r.rows).collect();
        let (mut obs, mut act, mut lp, mut adv, mut ret) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for _ in 0..self.cfg.epochs {
            order.shuffle(&mut rng);
            for idx in order.chunks_exact(mb) {
                obs.clear();
                act.clear();
                lp.clear();
                adv.clear();
                ret.clear();
                for &i in idx {
                    obs.extend_from_slice(&r.obs[i * o..(i + 1) * o]);
                    act.extend_from_slice(&r.actions[i * a_dim..(i + 1) * a_dim]);
                    lp.push(r.log_probs[i]);
                    adv.push(r.advantages[i]);
                    ret.push(r.returns[i]);
                }
                let (net, params, clip) = (&self.net, &self.params, self.cfg.clip);
                let per = mb.div_ceil(g);
                self.pool.install(|| {
                    shards.par_iter_mut().enumerate().for_each(|(k, s)| {
                        let (lo, hi) = ((k * per).min(mb), ((k + 1) * per).min(mb));
                        let b = Batch {
                            obs: &obs[lo * o..hi * o],
                            actions: &act[lo * a_dim..hi * a_dim],
                            log_probs: &lp[lo..hi],
                            advantages: &adv[lo..hi],
                            returns: &ret[lo..hi],
                        };
                        ppo_gradient(net, params, s, &b, mb, clip);
                    })
                });
                let norm =
                    (0..self.net.num_params).map(|j| shards.iter().map(|s| s.grad[j]).sum::<f32>().powi(2) as f64).sum::<f64>().sqrt()
                        as f32;
                if !norm.is_finite() {
                    // An overflowing ratio on some sample: drop this minibatch rather than the network.
                    total.skipped += 1;
                    continue;
                }
                let scale = if norm > self.cfg.max_grad_norm { self.cfg.max_grad_norm / norm } else { 1.0 };
                let grads: Vec<&[f32]> = shards.iter().map(|s| s.grad.as_slice()).collect();
                let (opt, params) = (&mut self.opt, &mut self.params);
                self.pool.install(|| opt.step(params, &grads, lr, scale));
                for s in &shards {
                    total.policy += s.sums.policy;
                    total.value += s.sums.value;
                    total.clipped += s.sums.clipped;
                    total.approx_kl += s.sums.approx_kl;
                }
            }
        }
        let n = ((r.rows / mb) * mb * self.cfg.epochs).max(1) as f64;
        LossSums {
            policy: total.policy / n,
            value: total.value / n,
            clipped: total.clipped,
            approx_kl: total.approx_kl / n,
            skipped: total.skipped,
        }
    }

    /// One PPO update: collect, optimise, advance the schedule.
    pub fn run_update<T: Task + Send + Sync>(
        &mut self,
        model: &MotionModel,
        data: &Dataset,
        task: &T,
        low_level: Option<&LowLevel>,
    ) -> Result<UpdateStats> {
        let t0 = std::time::Instant::now();
        let lr = self.learning_rate();
        let r = self.collect(model, data, task, low_level);
        if !r.advantages.iter().chain(&r.returns).all(|v| v.is_finite()) {
            // Rewards are finite (the envs reset diverged characters), so the networks are not.
            return Err(anyhow::anyhow!("update {}: non-finite values or advantages; the parameters diverged", self.update + 1));
        }
        let collect_s = t0.elapsed().as_secs_f32();
        let t1 = std::time::Instant::now();
        let l = self.optimise(&r);
        let update_s = t1.elapsed().as_secs_f32();
        self.update += 1;
        self.frames += r.rows as u64;
        let envs = self.cfg.envs as f32;
        let minutes = self.cfg.episode_frames as f32 / FPS / 60.0;
        let steps = ((r.rows / self.cfg.minibatch.min(r.rows)) * self.cfg.minibatch.min(r.rows) * self.cfg.epochs).max(1);
        Ok(UpdateStats {
            update: self.update,
            frames: self.frames,
            episode_return: (r.reward_sum / envs as f64) as f32,
            successes_per_minute: r.successes as f32 / envs / minutes,
            policy_loss: l.policy as f32,
            value_loss: l.value as f32,
            clip_fraction: l.clipped as f32 / steps as f32,
            approx_kl: l.approx_kl as f32,
            mean_std: self.net.std(&self.params).iter().sum::<f32>() / self.net.config.action as f32,
            lr,
            diverged: r.diverged,
            skipped_steps: l.skipped,
            collect_s,
            update_s,
            frames_per_s: r.rows as f32 / (collect_s + update_s),
        })
    }

    /// The policy file for the page and the evaluation (`mvae-policy/1`).
    pub fn policy_bytes(&self, info: &PolicyInfo, record: &impl Serialize) -> Vec<u8> {
        let mut w = TensorFileWriter::default();
        info.write(&mut w);
        w.meta_json("training", record);
        for e in &self.net.entries {
            w.f32(&e.name, &e.shape, &self.params[e.range()]);
        }
        w.to_bytes()
    }

    /// Parameters, Adam moments and position, to continue with [`Ppo::resume`].
    pub fn checkpoint_bytes(&self, info: &PolicyInfo, record: &impl Serialize) -> Vec<u8> {
        let mut w = TensorFileWriter::default();
        w.meta("format", CHECKPOINT_FORMAT).meta_json("policy", info).meta_json("ppo", &self.cfg).meta_json("training", record);
        w.meta("update", self.update.to_string()).meta("frames", self.frames.to_string()).meta("adam_step", self.opt.step.to_string());
        for e in &self.net.entries {
            let r = e.range();
            w.f32(&e.name, &e.shape, &self.params[r.clone()]).f32(&format!("adam.m.{}", e.name), &e.shape, &self.opt.m[r.clone()]).f32(
                &format!("adam.v.{}", e.name),
                &e.shape,
                &self.opt.v[r],
            );
        }
        w.to_bytes()
    }

    pub fn resume(bytes: &[u8]) -> Result<(Self, PolicyInfo)> {
        let f = TensorFile::from_bytes(bytes)?;
        if f.meta("format")? != CHECKPOINT_FORMAT {
            bail!("not a policy training checkpoint (format {})", f.meta("format")?);
        }
        let info: PolicyInfo = f.meta_json("policy")?;
        let mut p = Self::new(info.config.clone(), f.meta_json("ppo")?)?;
        p.update = f.meta("update")?.parse()?;
        p.frames = f.meta("frames")?.parse()?;
        p.opt.step = f.meta("adam_step")?.parse()?;
        read_into(&f, &p.net.entries, "", &mut p.params)?;
        read_into(&f, &p.net.entries, "adam.m.", &mut p.opt.m)?;
        read_into(&f, &p.net.entries, "adam.v.", &mut p.opt.v)?;
        Ok((p, info))
    }

    /// A new run (`cfg`, from update 1) that starts from a policy file's parameters rather than
    /// the orthogonal init, Adam's moments from zero: fine-tuning after a task change, or training
    /// on when only the exported policy is left.
    pub fn from_policy(bytes: &[u8], cfg: PpoConfig) -> Result<(Self, PolicyInfo)> {
        let f = TensorFile::from_bytes(bytes)?;
        let info = PolicyInfo::read(&f)?;
        let mut p = Self::new(info.config.clone(), PpoConfig { hidden: info.config.hidden.clone(), ..cfg })?;
        read_into(&f, &p.net.entries, "", &mut p.params)?;
        Ok((p, info))
    }
}

/// Every parameter's tensor `{prefix}{name}` from `f` into its range of `dst`.
fn read_into(f: &TensorFile, entries: &[ParamEntry], prefix: &str, dst: &mut [f32]) -> Result<()> {
    for e in entries {
        dst[e.range()].copy_from_slice(&f.f32_shaped(&format!("{prefix}{}", e.name), &e.shape)?.data);
    }
    Ok(())
}
