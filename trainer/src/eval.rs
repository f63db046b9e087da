//! `trainer eval-mvae`: random walks from start frames over all clips, measured as the mocap is.
//!
//! The measures answer the paper's questions about an MVAE: does it skate (Table 1's foot skate),
//! stay stable over long sequences, keep the data's speeds and gaits, turn both ways alike, move
//! its body rather than glide, and reconstruct motion it was not trained on.

use anyhow::Context as _;
use anyhow::{bail, Result};
use candle_core::{DType, Device, Tensor};
use candle_nn::VarBuilder;
use glam::{Quat, Vec2, Vec3};
use mvae::character::Root;
use mvae::controller::Characters;
use mvae::dataset::Dataset;
use mvae::divergence::{bone_error, divergence, MAX_BONE_ERROR, MAX_JOINT_DISTANCE};
use mvae::foot_skate::{calibrated_threshold, foot_joints, mean_skate_cm, stance_height, FootStep, SKATE_HEIGHT};
use mvae::model::motion_model::{tensors_with_prefix, MotionModel};
use mvae::model::Encoder;
use mvae::pose::PoseLayout;
use mvae::skeleton::Skeleton;
use mvae::speed::{self, SpeedHistogram};
use mvae::tensor_file::TensorFile;
use rand::rngs::SmallRng;
use rand::SeedableRng;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::Instant;

/// The paper's mocap foot skate (Table 1, cm/frame): the threshold H* for which this data's mocap
/// gives the same is reported too, as the paper calibrated H on its own data.
pub const PAPER_MOCAP_SKATE_CM: f64 = 0.10;
/// Root-speed bins (m/s) in which the body's motion is compared with the mocap's (gliding): the
/// speed histograms' ([`mvae::speed`]).
const SPEED_BIN: f32 = speed::BIN;

pub struct EvalOptions {
    pub starts: usize,
    pub frames: usize,
    /// The speeds of each walk's first frames are reported too: where a walk starts (a run or a
    /// walk clip) still shows in them, as it does on the page.
    pub early_frames: usize,
    pub diversity_starts: usize,
    pub diversity_walks: usize,
    pub diversity_frames: usize,
    pub seed: u64,
    /// A model with motion types: the type every step of the walks is conditioned on (`None`: the
    /// decoder's own prediction, from locomotion).
    pub hold_type: Option<usize>,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            starts: 64,
            frames: 10_000,
            early_frames: 1_000,
            diversity_starts: 8,
            diversity_walks: 8,
            diversity_frames: 300,
            seed: 7,
            hold_type: None,
        }
    }
}

/// Per-frame measures of one set of motions (the mocap's clips or the model's walks).
#[derive(Default, Clone)]
struct Measures {
    feet: Vec<FootStep>,
    bone_err_sum: f64,
    bone_err_n: usize,
    speeds: Vec<f32>,
    /// Heading change over 1 s windows (deg/s): the raw per-frame rate is mostly pelvis sway.
    turns: Vec<f32>,
    /// The same over the windows whose mean root speed is a run's ([`speed::RUNNING_SPEED`]).
    running_turns: Vec<f32>,
    /// Mean signed turning rate of each motion (deg/s).
    track_turn_rates: Vec<f64>,
    /// (root speed, mean joint displacement relative to the root) per frame, m/s and m/frame.
    body: Vec<(f32, f32)>,
    /// Σ |predicted joint velocity − change of joint position| (metres) and its count.
    velocity_gap_sum: f64,
    velocity_gap_n: usize,
}

/// What every track is measured against.
struct Context<'a> {
    sk: &'a Skeleton,
    layout: PoseLayout,
    feet: &'a [usize],
    stance: f32,
    fps: f32,
}

/// A motion followed frame by frame.
struct Track {
    m: Measures,
    prev: Option<(Vec<Vec3>, Vec<f32>)>,
    headings: Vec<f32>,
}

impl Track {
    fn new() -> Self {
        Self { m: Measures::default(), prev: None, headings: Vec::new() }
    }

    fn push(&mut self, cx: &Context, pose: &[f32], root: &Root, joints: Vec<Vec3>) {
        let (fps, l) = (cx.fps, &cx.layout);
        if let Some((prev, prev_pose)) = &self.prev {
            for &f in cx.feet {
                self.m.feet.push(FootStep::new(prev[f], joints[f], cx.stance));
            }
            // Joint velocities are world displacements in the current root space.
            let to_root = Quat::from_rotation_y(-root.heading);
            let (mut body, mut gap) = (0.0, 0.0);
            for j in 0..l.joints {
                body += (l.position(pose, j) - l.position(prev_pose, j)).length();
                gap += (to_root * (joints[j] - prev[j]) - l.velocity(pose, j)).length() as f64;
            }
            self.m.body.push((Vec2::new(pose[0], pose[1]).length() * fps, body / l.joints as f32));
            self.m.velocity_gap_sum += gap;
            self.m.velocity_gap_n += l.joints;
        }
        self.m.bone_err_sum += bone_error(cx.sk, &joints) as f64;
        self.m.bone_err_n += 1;
        self.m.speeds.push(speed::root_speed(pose, fps));
        // Unwrapped heading, for 1 s turning windows.
        let h = self.headings.last().map_or(root.heading, |last| last + pose[2]);
        self.headings.push(h);
        let w = fps.round() as usize;
        if self.headings.len() > w {
            let n = self.headings.len();
            let turn = (self.headings[n - 1] - self.headings[n - 1 - w]).to_degrees();
            self.m.turns.push(turn);
            let window_speed = self.m.speeds[n - w..].iter().sum::<f32>() / w as f32;
            if window_speed > speed::RUNNING_SPEED {
                self.m.running_turns.push(turn);
            }
        }
        self.prev = Some((joints, pose.to_vec()));
    }

    fn finish(mut self, fps: f32) -> Measures {
        if self.headings.len() > 1 {
            let n = self.headings.len();
            let secs = (n - 1) as f64 / fps as f64;
            self.m.track_turn_rates.push((self.headings[n - 1] - self.headings[0]).to_degrees() as f64 / secs);
        }
        self.m
    }
}

fn merge(tracks: impl IntoIterator<Item = Measures>) -> Measures {
    join_parts!(tracks => Measures {
        concat: [feet, speeds, turns, running_turns, track_turn_rates, body],
        sum: [bone_err_sum, bone_err_n, velocity_gap_sum, velocity_gap_n],
    })
}

/// Quantile `p` of sorted values.
pub fn quantile(s: &[f32], p: f32) -> f32 {
    s[((s.len() - 1) as f32 * p).round() as usize]
}

/// Fraction of frames faster than [`speed::RUNNING_SPEED`].
fn running_fraction(speeds: &[f32]) -> f64 {
    SpeedHistogram::of(speeds.iter().copied()).running_fraction()
}

/// Fraction of `speeds` in each [`speed::BIN`] (the last bin holds all faster).
fn speed_histogram(speeds: &[f32]) -> Vec<f64> {
    SpeedHistogram::of(speeds.iter().copied()).fractions()
}

fn distribution(v: &[f32]) -> Value {
    let mut s: Vec<f32> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return json!(null);
    }
    s.sort_by(f32::total_cmp);
    json!({ "mean": s.iter().sum::<f32>() / s.len() as f32, "p5": quantile(&s, 0.05), "p50": quantile(&s, 0.5), "p95": quantile(&s, 0.95) })
}

/// Mean and standard error of the mean.
pub fn mean_and_se(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, (var / n).sqrt())
}

/// The mocap's 5th percentile of body motion in each root-speed bin (bins with too few frames: none).
fn body_motion_floor(mocap: &Measures) -> Vec<Option<f32>> {
    let bins = (mocap.body.iter().map(|b| b.0).fold(0f32, f32::max) / SPEED_BIN) as usize + 1;
    let mut per: Vec<Vec<f32>> = vec![Vec::new(); bins];
    for &(v, b) in &mocap.body {
        per[(v / SPEED_BIN) as usize].push(b);
    }
    per.into_iter()
        .map(|mut b| {
            (b.len() >= 20).then(|| {
                b.sort_by(f32::total_cmp);
                quantile(&b, 0.05)
            })
        })
        .collect()
}

/// Fraction of frames whose body moves less than the mocap's 5th percentile at the same root speed
/// (the mocap itself scores about 0.05); frames at speeds the mocap has too few of are skipped.
fn gliding_fraction(m: &Measures, floor: &[Option<f32>]) -> f64 {
    let (mut below, mut n) = (0usize, 0usize);
    for &(v, b) in &m.body {
        if let Some(Some(f)) = floor.get((v / SPEED_BIN) as usize) {
            n += 1;
            below += usize::from(b < *f);
        }
    }
    below as f64 / n.max(1) as f64
}

fn summary(m: &Measures, calibrated: f32, floor: &[Option<f32>]) -> Value {
    let abs_turns: Vec<f32> = m.turns.iter().map(|t| t.abs()).collect();
    let abs_running_turns: Vec<f32> = m.running_turns.iter().map(|t| t.abs()).collect();
    let (turn, turn_se) = mean_and_se(&m.track_turn_rates);
    json!({
        "foot_skate_cm_per_frame": mean_skate_cm(&m.feet, SKATE_HEIGHT),
        "foot_skate_cm_per_frame_at_calibrated_threshold": mean_skate_cm(&m.feet, calibrated),
        "bone_error_cm": 100.0 * m.bone_err_sum / m.bone_err_n.max(1) as f64,
        "root_speed_m_per_s": distribution(&m.speeds),
        "running_fraction": running_fraction(&m.speeds),
        "turning_rate_deg_per_s_1s_window": distribution(&m.turns),
        "abs_turning_rate_deg_per_s_1s_window": distribution(&abs_turns),
        "abs_turning_rate_deg_per_s_1s_window_running": distribution(&abs_running_turns),
        "signed_turning_rate_deg_per_s": { "mean": turn, "standard_error": turn_se, "tracks": m.track_turn_rates.len() },
        "gliding_fraction": gliding_fraction(m, floor),
        "velocity_position_gap_cm_per_frame": 100.0 * m.velocity_gap_sum / m.velocity_gap_n.max(1) as f64,
    })
}

/// Start frames spread over all non-empty captured clips (not synthesised ones): clip `k·C/n`, a
/// third of the way in.
pub fn spread_starts(d: &Dataset, n: usize) -> Vec<usize> {
    let clips: Vec<_> = d.clips.iter().filter(|c| !c.is_empty() && !c.is_synthetic()).collect();
    (0..n).map(|k| clips[k * clips.len() / n].mid_motion()).collect()
}

/// The measures of the captured clips (synthesised ones left out).
fn mocap_measures(d: &Dataset, cx: &Context) -> Measures {
    merge(d.clips.iter().filter(|c| !c.is_synthetic()).map(|c| {
        let mut t = Track::new();
        let mut root = Root::default();
        for i in c.start..c.end {
            root.integrate(d.frame(i));
            t.push(cx, d.frame(i), &root, root.world_joints(&d.layout, d.frame(i)));
        }
        t.finish(d.fps)
    }))
}

/// Per walk, the frame at which it diverged and why, if it did.
type Divergences = Vec<Option<(usize, &'static str)>>;

/// One random walk step of every character, each conditioned on `hold_type` if there is one.
fn walk_step(chars: &mut Characters, model: &MotionModel, hold_type: Option<usize>, rng: &mut SmallRng) {
    if let Some(t) = hold_type {
        (0..chars.len()).for_each(|i| chars.force_motion_type(i, t, 1));
    }
    chars.random_walk_step(model, rng);
}

/// The random walks from the spread start frames, each measured up to its first diverged frame;
/// where and why each that diverged did; and how many measured frames were of each motion type
/// (one count for a model without types).
fn random_walks(
    model: &MotionModel,
    d: &Dataset,
    cx: &Context,
    o: &EvalOptions,
    rng: &mut SmallRng,
) -> (Vec<Track>, Divergences, Vec<usize>) {
    let starts = spread_starts(d, o.starts);
    let poses: Vec<&[f32]> = starts.iter().map(|&i| d.frame(i)).collect();
    let mut chars = Characters::new(model, &poses, vec![Root::default(); poses.len()]);
    let mut tracks: Vec<Track> = (0..poses.len()).map(|_| Track::new()).collect();
    let mut diverged = vec![None; poses.len()];
    let mut by_type = vec![0; model.info.config.motion_types.len().max(1)];
    for frame in 0..o.frames {
        walk_step(&mut chars, model, o.hold_type, rng);
        for (i, t) in tracks.iter_mut().enumerate() {
            if diverged[i].is_some() {
                continue;
            }
            let pose = chars.pose(i);
            let joints = chars.roots[i].world_joints(&d.layout, pose);
            if let Some(why) = divergence(cx.sk, &d.layout, pose) {
                diverged[i] = Some((frame + 1, why));
                continue;
            }
            by_type[chars.motion_type(i)] += 1;
            t.push(cx, pose, &chars.roots[i], joints);
        }
    }
    (tracks, diverged, by_type)
}

/// Several walks from each of a few start frames: the mean pairwise distance of their roots
/// after some frames per start (among those that did not diverge), and the share that diverged.
fn diversity(model: &MotionModel, d: &Dataset, o: &EvalOptions, rng: &mut SmallRng) -> (Vec<f32>, f32) {
    let starts = spread_starts(d, o.diversity_starts);
    let poses: Vec<&[f32]> = starts.iter().flat_map(|&i| std::iter::repeat_n(d.frame(i), o.diversity_walks)).collect();
    let mut chars = Characters::new(model, &poses, vec![Root::default(); poses.len()]);
    let mut alive = vec![true; poses.len()];
    for _ in 0..o.diversity_frames {
        walk_step(&mut chars, model, o.hold_type, rng);
        for (i, ok) in alive.iter_mut().enumerate() {
            *ok &= divergence(&d.skeleton, &d.layout, chars.pose(i)).is_none();
        }
    }
    let mut spreads = Vec::new();
    for s in 0..o.diversity_starts {
        let idx: Vec<usize> = (s * o.diversity_walks..(s + 1) * o.diversity_walks).filter(|&i| alive[i]).collect();
        let mut sum = 0.0;
        let mut n = 0;
        for (k, &a) in idx.iter().enumerate() {
            for &b in &idx[k + 1..] {
                sum += (chars.roots[a].position - chars.roots[b].position).length();
                n += 1;
            }
        }
        if n > 0 {
            spreads.push(sum / n as f32);
        }
    }
    (spreads, alive.iter().filter(|a| !**a).count() as f32 / alive.len() as f32)
}

pub fn evaluate(model: &MotionModel, d: &Dataset, o: &EvalOptions) -> Result<Value> {
    if model.info.layout != d.layout {
        bail!("the model's pose layout ({} joints) does not match the dataset's ({})", model.info.layout.joints, d.layout.joints);
    }
    if d.clips.iter().all(|c| c.len() < 2 || c.is_synthetic()) {
        bail!("the dataset has no captured clip of two frames or more to evaluate against");
    }
    let sk = &d.skeleton;
    let feet = foot_joints(sk);
    let stance = stance_height(d, &feet);
    let cx = Context { sk, layout: d.layout, feet: &feet, stance, fps: d.fps };

    let mocap = mocap_measures(d, &cx);
    let calibrated = calibrated_threshold(&mocap.feet, PAPER_MOCAP_SKATE_CM);
    let floor = body_motion_floor(&mocap);
    let mut rng = SmallRng::seed_from_u64(o.seed);
    let types = &model.info.config.motion_types;
    if let Some(t) = o.hold_type.filter(|&t| t >= types.len()) {
        bail!("motion type {t} of a model with {} types", types.len());
    }
    let (tracks, diverged, by_type) = random_walks(model, d, &cx, o, &mut rng);
    let early: Vec<f32> = tracks.iter().flat_map(|t| t.m.speeds.iter().take(o.early_frames).copied()).collect();
    let walks = merge(tracks.into_iter().map(|t| t.finish(d.fps)));
    let (spreads, div_diverged) = diversity(model, d, o, &mut rng);
    let div_mean = spreads.iter().sum::<f32>() / spreads.len().max(1) as f32;

    let (ms, ws) = (summary(&mocap, calibrated, &floor), summary(&walks, calibrated, &floor));
    let ratio = |key: &str| ws[key].as_f64().unwrap_or(f64::NAN) / ms[key].as_f64().unwrap_or(f64::NAN);
    let turn = &ws["signed_turning_rate_deg_per_s"];
    let (turn_mean, turn_se) = (turn["mean"].as_f64().unwrap_or(f64::NAN), turn["standard_error"].as_f64().unwrap_or(f64::NAN));
    let n_diverged = diverged.iter().flatten().count();
    let measured = by_type.iter().sum::<usize>().max(1) as f64;
    let walk_types: serde_json::Map<String, Value> =
        types.iter().zip(&by_type).map(|(t, &n)| (t.clone(), json!(n as f64 / measured))).collect();
    Ok(json!({
        "walks": o.starts,
        "frames_per_walk": o.frames,
        "motion_type_held": o.hold_type.map_or(Value::Null, |t| json!(types[t])),
        "walk_frames_by_motion_type": walk_types,
        "stance_toe_height_cm": 100.0 * stance,
        "skate_height_threshold_cm": 100.0 * SKATE_HEIGHT,
        "calibrated_skate_threshold_cm": 100.0 * calibrated,
        "calibrated_for_mocap_skate_cm_per_frame": PAPER_MOCAP_SKATE_CM,
        "foot_joints": feet.iter().map(|&f| sk.names[f].clone()).collect::<Vec<_>>(),
        "mocap": ms,
        "model": ws,
        "diverged_walks": n_diverged,
        "diverged_definition": format!(
            "non-finite pose, mean bone-length error above {} cm, or a joint farther than {} m from the root",
            100.0 * MAX_BONE_ERROR, MAX_JOINT_DISTANCE
        ),
        "diverged": diverged.iter().enumerate().filter_map(|(i, d)| d.map(|(f, why)| json!({ "walk": i, "frame": f, "reason": why }))).collect::<Vec<_>>(),
        "model_over_mocap": {
            "foot_skate": ratio("foot_skate_cm_per_frame"),
            "foot_skate_at_calibrated_threshold": ratio("foot_skate_cm_per_frame_at_calibrated_threshold"),
            "root_speed_p95": ws["root_speed_m_per_s"]["p95"].as_f64().unwrap_or(f64::NAN) / ms["root_speed_m_per_s"]["p95"].as_f64().unwrap_or(f64::NAN),
            "running_fraction": ratio("running_fraction"),
            "signed_turning_rate_in_standard_errors": turn_mean / turn_se,
        },
        "model_first_frames": {
            "frames_per_walk": o.early_frames,
            "root_speed_m_per_s": distribution(&early),
            "running_fraction": running_fraction(&early),
        },
        "speed_histogram": {
            "bin_m_per_s": SPEED_BIN,
            "last_bin_from_m_per_s": speed::TOP,
            "mocap": speed_histogram(&mocap.speeds),
            "model": speed_histogram(&walks.speeds),
            "model_first_frames": speed_histogram(&early),
        },
        "diversity": {
            "start_frames": o.diversity_starts,
            "walks_per_start": o.diversity_walks,
            "after_frames": o.diversity_frames,
            "mean_pairwise_root_distance_m": div_mean,
            "diverged_fraction": div_diverged,
            "per_start_m": spreads,
        },
    }))
}

/// Teacher-forced next-frame reconstruction of a training checkpoint (encoder's mean latent, then
/// the decoder), mean squared error per feature in normalised units, over the clips `held_out`
/// accepts and over the others.
pub fn reconstruction(
    checkpoint: &TensorFile,
    model: &MotionModel,
    d: &Dataset,
    held_out: impl Fn(&mvae::dataset::Clip) -> bool,
) -> Result<Value> {
    let device = Device::Cpu;
    let vb = VarBuilder::from_tensors(tensors_with_prefix(checkpoint, "encoder.", &device)?, DType::F32, &device);
    let encoder = Encoder::new(&model.info.config, vb)?;
    let f = model.pose_size();
    let mut frames = d.frames.clone();
    model.info.norm.normalise(&mut frames);
    let frames = model.representations(frames, |i| d.motion_type(i));
    let mut errors = [(0f64, 0usize), (0f64, 0usize)];
    for c in d.clips.iter().filter(|c| c.len() >= 2) {
        let n = c.len() - 1;
        let prev = Tensor::from_slice(&frames[c.start * f..(c.end - 1) * f], (n, f), &device)?;
        let cur = Tensor::from_slice(&frames[(c.start + 1) * f..c.end * f], (n, f), &device)?;
        let (mu, _) = encoder.forward(&prev, &cur)?;
        let (pred, _) = model.decoder.forward(&prev, &mu)?;
        let se = (pred - &cur)?.sqr()?.sum_all()?.to_scalar::<f32>()? as f64;
        let e = &mut errors[usize::from(held_out(c))];
        e.0 += se;
        e.1 += n * f;
    }
    let mse = |(s, n): (f64, usize)| if n == 0 { json!(null) } else { json!(s / n as f64) };
    Ok(json!({
        "training_clips_mse": mse(errors[0]),
        "held_out_clips_mse": mse(errors[1]),
        "held_out_frames": errors[1].1 / f,
    }))
}

/// How far two models' random walks drift apart with identical latents (e.g. f16 against f32
/// weights): mean joint distance in metres after each of `checkpoints` frames.
pub fn compare(a: &MotionModel, b: &MotionModel, d: &Dataset, walks: usize, checkpoints: &[usize], seed: u64) -> Result<Value> {
    let starts = spread_starts(d, walks);
    let poses: Vec<&[f32]> = starts.iter().map(|&i| d.frame(i)).collect();
    let mut ca = Characters::new(a, &poses, vec![Root::default(); poses.len()]);
    let mut cb = Characters::new(b, &poses, vec![Root::default(); poses.len()]);
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut out = serde_json::Map::new();
    let last = checkpoints.iter().copied().max().unwrap_or(0);
    for t in 1..=last {
        let z = mvae::controller::random_latents(&mut rng, poses.len() * a.latent_size());
        ca.step(a, &z);
        cb.step(b, &z);
        if checkpoints.contains(&t) {
            // Walks that diverged (non-finite) in either model are left out and counted.
            let (mut sum, mut n, mut diverged) = (0.0, 0, 0);
            for i in 0..poses.len() {
                let ja = ca.roots[i].world_joints(&d.layout, ca.pose(i));
                let jb = cb.roots[i].world_joints(&d.layout, cb.pose(i));
                if ja.iter().chain(&jb).any(|p| !p.is_finite()) {
                    diverged += 1;
                    continue;
                }
                for (p, q) in ja.iter().zip(&jb) {
                    sum += (*p - *q).length();
                    n += 1;
                }
            }
            out.insert(format!("after_{t}_frames"), json!({ "mean_joint_distance_m": sum / n.max(1) as f32, "diverged_walks": diverged }));
        }
    }
    Ok(json!({ "walks": walks, "same_latents": out }))
}

/// What an evaluation of a model reads, and how it reports (`eval-mvae`, `eval-actions`).
#[derive(clap::Args)]
pub struct EvalInputs {
    /// Model file or training checkpoint.
    #[arg(long)]
    pub model: PathBuf,
    /// The dataset whose clips the model is measured against (and its walks start from).
    #[arg(long)]
    pub dataset: PathBuf,
    /// Print JSON only.
    #[arg(long)]
    pub json: bool,
}

/// Command-line arguments of `trainer eval-mvae`.
#[derive(clap::Args)]
pub struct EvalMvaeArgs {
    #[command(flatten)]
    pub inputs: EvalInputs,
    #[arg(long, default_value_t = 64, value_parser = crate::flags::count_to(crate::flags::MAX_CHARACTERS))]
    pub walks: usize,
    #[arg(long, default_value_t = 10_000, value_parser = crate::flags::count())]
    pub frames: usize,
    /// Also compare against this model (e.g. its f16 export): same latents, joint drift.
    #[arg(long)]
    pub against: Option<PathBuf>,
    /// Write the root-speed histograms of the walks and the mocap here (SVG).
    #[arg(long)]
    pub speed_plot: Option<PathBuf>,
    /// A model with motion types: condition every step of the walks on this type (e.g.
    /// `locomotion`); without it, the decoder predicts the type from locomotion on.
    #[arg(long)]
    pub hold_type: Option<String>,
}

/// `trainer eval-mvae`: the report as JSON on stdout.
pub fn run(args: EvalMvaeArgs) -> Result<()> {
    let EvalMvaeArgs { inputs: EvalInputs { model, dataset, json }, walks, frames, against, speed_plot, hold_type } = args;
    // Every walk frame's measures are kept (about 60 bytes): 50 M frames is some 3 GB.
    const MAX_WALK_FRAMES: usize = 50_000_000;
    if walks * frames > MAX_WALK_FRAMES {
        bail!("--walks {walks} × --frames {frames} is more than {MAX_WALK_FRAMES} frames to measure: fewer walks or frames");
    }
    if let Some(plot) = &speed_plot {
        let mut inputs = vec![("--model", model.as_path()), ("--dataset", dataset.as_path())];
        inputs.extend(against.as_deref().map(|a| ("--against", a)));
        crate::io::distinct_outputs(&[("--speed-plot", plot)], &inputs)?;
    }
    let data = Dataset::load(&dataset).map_err(anyhow::Error::msg)?;
    let bytes = std::fs::read(&model).with_context(|| format!("reading {}", model.display()))?;
    let m = MotionModel::from_bytes(&bytes).with_context(|| format!("loading {}", model.display()))?;
    crate::io::same_layout(&m, &model, &data, &dataset)?;
    let t = Instant::now();
    let types = &m.info.config.motion_types;
    let hold_type = match hold_type {
        Some(name) => {
            Some(types.iter().position(|t| *t == name).with_context(|| format!("--hold-type {name}: the model's types are {types:?}"))?)
        }
        None => None,
    };
    let opts = EvalOptions { starts: walks, frames, hold_type, ..Default::default() };
    let mut report = evaluate(&m, &data, &opts)?;
    let file = mvae::tensor_file::TensorFile::from_bytes(&bytes)?;
    let record: Option<crate::train::TrainingRecord> = file.meta_json("training").ok();
    report["training"] = serde_json::to_value(&record)?;
    // Held-out reconstruction needs the encoder, which only checkpoints keep.
    let cfg = record.as_ref().map(|r| r.config.clone()).or_else(|| file.meta_json::<crate::train::TrainConfig>("train").ok());
    report["reconstruction"] = match cfg {
        Some(c) if file.f32s.contains_key("encoder.fc1.weight") => {
            reconstruction(&file, &m, &data, |clip| crate::train::held_out(clip, c.hold_out_every))?
        }
        _ => serde_json::json!("needs a training checkpoint (it keeps the encoder and the held-out clips)"),
    };
    if let Some(other) = against {
        let o = crate::io::load_model(&other)?;
        if o.info.layout != m.info.layout || o.latent_size() != m.latent_size() {
            bail!("{} and {} describe different poses or latents: nothing to compare", other.display(), model.display());
        }
        report["against"] = compare(&m, &o, &data, walks, &[30, 100, 300], 11)?;
        report["against"]["model"] = serde_json::json!(other.display().to_string());
    }
    if let Some(path) = speed_plot {
        plot_speeds(&path, &report, &model)?;
    }
    println!("{}", serde_json::to_string_pretty(&report)?);
    if !json {
        eprintln!("evaluated in {:.1} s", t.elapsed().as_secs_f32());
    }
    Ok(())
}

/// The report's speed histograms as lines over the bins' centres (percent of frames).
fn plot_speeds(path: &std::path::Path, report: &Value, model: &std::path::Path) -> Result<()> {
    let h = &report["speed_histogram"];
    let early = format!("model, first {} frames", report["model_first_frames"]["frames_per_walk"]);
    let series: Vec<(&str, Vec<(f32, f32)>)> =
        [("mocap", "mocap"), ("model, whole walks", "model"), (early.as_str(), "model_first_frames")]
            .into_iter()
            .map(|(name, key)| {
                let bins = h[key].as_array().map(|a| a.iter().filter_map(Value::as_f64).collect::<Vec<f64>>()).unwrap_or_default();
                (name, bins.iter().enumerate().map(|(i, f)| ((i as f32 + 0.5) * SPEED_BIN, 100.0 * *f as f32)).collect())
            })
            .collect();
    let title = format!("root speed of random walks: {}", model.display());
    crate::plot::learning_curves(path, &title, "root speed (m/s; last bin: faster)", &series)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gliding_is_body_motion_below_the_mocap_floor() {
        let mocap = Measures { body: (0..100).map(|i| (1.1, 0.01 + 0.0001 * i as f32)).collect(), ..Default::default() };
        let floor = body_motion_floor(&mocap);
        assert!((floor[4].unwrap() - 0.0105).abs() < 1e-4, "{:?}", floor[4]);
        assert_eq!(floor[0], None);
        // Half the frames frozen at the same speed, one at a speed the mocap lacks (skipped).
        let mut walk = Measures { body: vec![(1.2, 0.0001); 5], ..Default::default() };
        walk.body.extend(vec![(1.2, 0.02); 5]);
        walk.body.push((0.1, 0.0));
        assert!((gliding_fraction(&walk, &floor) - 0.5).abs() < 1e-9);
    }

    #[test]
    fn signed_turn_standard_error() {
        let (m, se) = mean_and_se(&[1.0, -1.0, 1.0, -1.0]);
        assert_eq!(m, 0.0);
        assert!((se - (4.0f64 / 3.0 / 4.0).sqrt()).abs() < 1e-12);
    }
}
