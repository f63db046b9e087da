//! `trainer eval-actions` (issue 36): every action of a model with motion types, triggered from
//! random locomotion states by forcing its type ([`Characters::force_motion_type`]), against the
//! same measures of the mocap clips of that type (docs/mvae-training.md, "Acyclic actions").
//!
//! Each trigger starts from a captured locomotion frame, moves [`WARM_UP_S`] under its [`Driver`]
//! (so the state is the model's own), is forced into the action's type for `--steps` decoder steps,
//! and goes on under the driver: the random walk, or a Joystick policy trained on the model asked
//! to walk ([`WALK_SPEED`]) in a direction drawn per trigger, which hands the latents to the prior
//! while the character is in an action ([`Envs::step_policy`]), as on the page. It succeeded if
//! the action's [`Signature`] shows within [`SUCCESS_WINDOW_S`] of the trigger, and came back to locomotion if the root moves faster than
//! [`MOVING_SPEED`] within [`BACK_WINDOW_S`] after the forced steps end.

use crate::eval::quantile;
use anyhow::{bail, Result};
use mvae::action::Signature;
use mvae::character::Root;
use mvae::controller::policy::Policy;
use mvae::controller::ACTION_STEPS;
use mvae::dataset::{Clip, Dataset};
use mvae::divergence::character_diverged;
use mvae::env::Envs;
use mvae::foot_skate::{clips_skate_cm, mean_skate_cm, Feet, SKATE_HEIGHT};
use mvae::model::MotionModel;
use mvae::speed::root_speed;
use mvae::task::joystick::WALK_SPEED;
use mvae::task::{Joystick, Task};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use serde_json::{json, Value};
use std::path::PathBuf;

/// Seconds under the [`Driver`] before the trigger.
pub const WARM_UP_S: f32 = 1.0;
/// An action succeeded if its signature shows within this many seconds of the trigger.
pub const SUCCESS_WINDOW_S: f32 = 3.0;
/// Back to locomotion: root speed above [`MOVING_SPEED`] within this many seconds after the forced steps.
pub const BACK_WINDOW_S: f32 = 4.0;
/// m/s.
pub const MOVING_SPEED: f32 = 0.5;

#[derive(clap::Args)]
pub struct EvalActionsArgs {
    /// A model with motion types, and the typed dataset it was trained on.
    #[command(flatten)]
    pub inputs: crate::eval::EvalInputs,
    /// Triggers per action.
    #[arg(long, default_value_t = 100, value_parser = crate::flags::count())]
    pub triggers: usize,
    /// Decoder steps each action's type is forced for (the paper's 10).
    #[arg(long, default_value_t = ACTION_STEPS, value_parser = crate::flags::count())]
    pub steps: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A Joystick policy trained on the model: it drives the characters, asked to walk, instead of
    /// the random walk.
    #[arg(long)]
    pub joystick: Option<PathBuf>,
}

/// What moves the characters before, during and after the forced steps.
#[derive(Clone, Copy)]
pub enum Driver<'a> {
    /// z ~ N(0, I) each step.
    RandomWalk,
    /// A Joystick policy asked for [`WALK_SPEED`] in a direction drawn per trigger.
    Joystick(&'a Policy),
}

impl Driver<'_> {
    pub fn describe(&self) -> String {
        match self {
            Driver::RandomWalk => "random walk".into(),
            Driver::Joystick(p) => format!("Joystick policy (trained on decoder {}) asked to walk at {WALK_SPEED} m/s", p.info.decoder),
        }
    }
}

/// What the triggers of one action did.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub succeeded: usize,
    pub back_to_locomotion: usize,
    pub diverged: usize,
    /// Seconds from the trigger to the signature, of those that succeeded.
    pub seconds_to_signature: Vec<f32>,
    /// Foot skate (cm per foot and frame) from the trigger to the end of the success window.
    pub skate_cm: f64,
}

/// Characters under a [`Driver`]: the Joystick task's environments either way (the random walk
/// only uses their characters).
struct Driven<'a> {
    envs: Envs<Joystick>,
    driver: Driver<'a>,
    rng: SmallRng,
}

impl Driven<'_> {
    /// One step of every character; which ones diverged in it (the environments restart those).
    fn step(&mut self, model: &MotionModel, data: &Dataset) -> Result<Vec<bool>> {
        match self.driver {
            Driver::RandomWalk => {
                self.envs.chars.random_walk_step(model, &mut self.rng);
                Ok(vec![false; self.envs.len()])
            }
            Driver::Joystick(p) => Ok(self.envs.step_policy(model, data, p, 0.0)?.diverged),
        }
    }
}

#[allow(clippy::too_many_arguments)]
/// Trigger motion type `t` from the poses `starts` (feature units) of `data`, all at once, under
/// `driver`; skate measured on `feet`.
pub fn trigger(
    model: &MotionModel,
    data: &Dataset,
    feet: &Feet,
    t: usize,
    sig: &Signature,
    starts: &[&[f32]],
    steps: usize,
    driver: Driver,
    seed: u64,
) -> Result<Outcome> {
    let (layout, sk, fps) = (&model.info.layout, &model.info.skeleton, data.fps);
    let n = starts.len();
    let walk = Joystick { random_commands: false, speed: WALK_SPEED, ..Joystick::default() };
    let mut d = Driven { envs: Envs::new(model, data, walk, None, n, seed), driver, rng: SmallRng::seed_from_u64(seed) };
    for (i, pose) in starts.iter().enumerate() {
        d.envs.place(model, i, pose, Root::default());
        d.envs.tasks[i].direction = d.rng.random_range(0.0..std::f32::consts::TAU);
    }
    let frames = |s: f32| (s * fps).round() as usize;
    let mut diverged = vec![false; n];
    for _ in 0..frames(WARM_UP_S) {
        d.step(model, data)?.iter().zip(&mut diverged).for_each(|(now, ever)| *ever |= now);
    }
    for i in 0..n {
        d.envs.chars.force_motion_type(i, t, steps);
    }
    let (success_end, back_end) = (frames(SUCCESS_WINDOW_S), steps + frames(BACK_WINDOW_S));
    let mut shown: Vec<Option<usize>> = vec![None; n];
    let mut back = vec![false; n];
    let mut foot_steps = Vec::new();
    let mut joints: Vec<_> = (0..n).map(|i| d.envs.chars.roots[i].world_joints(layout, d.envs.chars.pose(i))).collect();
    for k in 1..=success_end.max(back_end) {
        let restarted = d.step(model, data)?;
        for i in 0..n {
            if diverged[i] {
                continue;
            }
            let (pose, root) = (d.envs.chars.pose(i), &d.envs.chars.roots[i]);
            if restarted[i] || character_diverged(sk, layout, pose, root) {
                diverged[i] = true;
                continue;
            }
            let now = root.world_joints(layout, pose);
            if k <= success_end {
                foot_steps.extend(feet.steps(&joints[i], &now));
                if shown[i].is_none() && sig.shows(layout, pose) {
                    shown[i] = Some(k);
                }
            }
            if k > steps && k <= back_end && root_speed(pose, fps) > MOVING_SPEED {
                back[i] = true;
            }
            joints[i] = now;
        }
    }
    let ok = |i: usize| !diverged[i];
    Ok(Outcome {
        succeeded: (0..n).filter(|&i| ok(i) && shown[i].is_some()).count(),
        back_to_locomotion: (0..n).filter(|&i| ok(i) && back[i]).count(),
        diverged: diverged.iter().filter(|&&d| d).count(),
        seconds_to_signature: (0..n).filter(|&i| ok(i)).filter_map(|i| shown[i]).map(|k| k as f32 / fps).collect(),
        skate_cm: mean_skate_cm(&foot_steps, SKATE_HEIGHT),
    })
}

fn median(mut v: Vec<f32>) -> Option<f32> {
    v.sort_by(f32::total_cmp);
    (!v.is_empty()).then(|| quantile(&v, 0.5))
}

/// The evaluation of every action type that has a [`Signature`] under `driver`, as JSON.
pub fn evaluate(model: &MotionModel, data: &Dataset, triggers: usize, steps: usize, driver: Driver, seed: u64) -> Result<Value> {
    let types = &model.info.config.motion_types;
    if types.is_empty() {
        bail!("the model has no motion types: train it on an import with --motion-types");
    }
    if let Driver::Joystick(p) = driver {
        p.info.check(Joystick::NAME, Joystick::FEATURES, model.latent_size(), model)?;
    }
    if data.motion_types.names != *types {
        bail!("the dataset's motion types {:?} are not the model's {types:?}", data.motion_types.names);
    }
    let captured_of = |c: &Clip, t: usize| !c.is_synthetic() && data.motion_type(c.start) == t;
    let locomotion: Vec<usize> = data.clips.iter().filter(|c| captured_of(c, 0)).map(|c| c.mid_motion()).collect();
    if locomotion.is_empty() {
        bail!("the dataset has no captured locomotion clips to start from");
    }
    let mut rng = SmallRng::seed_from_u64(seed);
    let starts: Vec<&[f32]> = (0..triggers).map(|_| data.frame(locomotion[rng.random_range(0..locomotion.len())])).collect();
    let feet = Feet::of(data);
    let frames_by_type = data.motion_types.frames_by_type();
    let mut actions = Vec::new();
    for (t, name) in types.iter().enumerate().skip(1) {
        let Some(sig) = Signature::of(name, &data.skeleton) else { continue };
        // The mocap: does each clip of the type show the signature, and how soon.
        let clips: Vec<&Clip> = data.clips.iter().filter(|c| captured_of(c, t)).collect();
        let mocap_first: Vec<Option<f32>> = clips
            .iter()
            .map(|c| (c.start..c.end).position(|i| sig.shows(&data.layout, data.frame(i))).map(|k| k as f32 / data.fps))
            .collect();
        let mocap_skate = clips_skate_cm(data, |c| captured_of(c, t), &feet.joints, feet.stance, SKATE_HEIGHT);
        let o = trigger(model, data, &feet, t, &sig, &starts, steps, driver, seed.wrapping_add(t as u64))?;
        let rate = |k: usize| k as f64 / triggers as f64;
        actions.push(json!({
            "type": name,
            "frames_of_data": frames_by_type[t],
            "clips": clips.len(),
            "signature": format!("{sig:?}"),
            "triggers": triggers,
            "success_rate": rate(o.succeeded),
            "median_seconds_to_signature": median(o.seconds_to_signature),
            "back_to_locomotion_rate": rate(o.back_to_locomotion),
            "diverged": o.diverged,
            "skate_cm_per_frame": o.skate_cm,
            "mocap_skate_cm_per_frame": mocap_skate,
            "skate_over_mocap": o.skate_cm / mocap_skate,
            "mocap_signature_rate": mocap_first.iter().filter(|f| f.is_some()).count() as f64 / clips.len().max(1) as f64,
            "mocap_median_seconds_to_signature": median(mocap_first.into_iter().flatten().collect()),
        }));
    }
    Ok(json!({
        "model": model.file_hash,
        "forced_steps": steps,
        "driver": driver.describe(),
        "definitions": {
            "trigger": format!("from a captured locomotion frame, {WARM_UP_S} s under the driver, then the type forced for the forced steps"),
            "success": format!("the signature shows within {SUCCESS_WINDOW_S} s of the trigger"),
            "back_to_locomotion": format!("root speed above {MOVING_SPEED} m/s within {BACK_WINDOW_S} s after the forced steps"),
        },
        "actions": actions,
    }))
}

pub fn run(args: EvalActionsArgs) -> Result<()> {
    let (path, json) = (&args.inputs.model, args.inputs.json);
    let model = MotionModel::from_bytes(&std::fs::read(path)?).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let data = Dataset::load(&args.inputs.dataset).map_err(anyhow::Error::msg)?;
    let policy = match &args.joystick {
        Some(p) => Some(Policy::from_bytes(&std::fs::read(p)?).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?),
        None => None,
    };
    let driver = policy.as_ref().map_or(Driver::RandomWalk, Driver::Joystick);
    let v = evaluate(&model, &data, args.triggers, args.steps, driver, args.seed)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("actions forced for {} steps, {} triggers each, under the {}:", args.steps, args.triggers, driver.describe());
    for a in v["actions"].as_array().into_iter().flatten() {
        println!(
            "  {:<12} success {:>5.1} % (mocap clips {:>5.1} %), back to locomotion {:>5.1} %, diverged {}, skate {:.2} × the clips'",
            a["type"].as_str().unwrap_or("?"),
            100.0 * a["success_rate"].as_f64().unwrap_or(f64::NAN),
            100.0 * a["mocap_signature_rate"].as_f64().unwrap_or(f64::NAN),
            100.0 * a["back_to_locomotion_rate"].as_f64().unwrap_or(f64::NAN),
            a["diverged"],
            a["skate_over_mocap"].as_f64().unwrap_or(f64::NAN),
        );
    }
    Ok(())
}
