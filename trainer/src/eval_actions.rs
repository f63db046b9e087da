//! `trainer eval-actions` (issue 36): every action of a model with motion types, triggered from
//! random locomotion states by forcing its type ([`Characters::force_motion_type`]), against the
//! same measures of the mocap clips of that type (docs/mvae-training.md, "Acyclic actions").
//!
//! Each trigger starts from a captured locomotion frame, walks [`WARM_UP_S`] under the random walk
//! (so the state is the model's own), is forced into the action's type for `--steps` decoder steps,
//! and goes on under the random walk. It succeeded if the action's [`Signature`] shows within
//! [`SUCCESS_WINDOW_S`] of the trigger, and came back to locomotion if the root moves faster than
//! [`MOVING_SPEED`] within [`BACK_WINDOW_S`] after the forced steps end.

use crate::eval::quantile;
use anyhow::{bail, Result};
use mvae::action::Signature;
use mvae::character::Root;
use mvae::controller::{Characters, ACTION_STEPS};
use mvae::dataset::{Clip, Dataset};
use mvae::divergence::character_diverged;
use mvae::foot_skate::{clips_skate_cm, mean_skate_cm, Feet, SKATE_HEIGHT};
use mvae::model::MotionModel;
use mvae::speed::root_speed;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use serde_json::{json, Value};

/// Seconds of random walk before the trigger.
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

#[allow(clippy::too_many_arguments)]
/// Trigger motion type `t` from the poses `starts` (feature units), all at once; skate measured on `feet`.
pub fn trigger(
    model: &MotionModel,
    fps: f32,
    feet: &Feet,
    t: usize,
    sig: &Signature,
    starts: &[&[f32]],
    steps: usize,
    seed: u64,
) -> Outcome {
    let (layout, sk) = (&model.info.layout, &model.info.skeleton);
    let n = starts.len();
    let mut chars = Characters::new(model, starts, vec![Root::default(); n]);
    let mut rng = SmallRng::seed_from_u64(seed);
    let frames = |s: f32| (s * fps).round() as usize;
    for _ in 0..frames(WARM_UP_S) {
        chars.random_walk_step(model, &mut rng);
    }
    for i in 0..n {
        chars.force_motion_type(i, t, steps);
    }
    let (success_end, back_end) = (frames(SUCCESS_WINDOW_S), steps + frames(BACK_WINDOW_S));
    let mut shown: Vec<Option<usize>> = vec![None; n];
    let (mut back, mut diverged) = (vec![false; n], vec![false; n]);
    let mut foot_steps = Vec::new();
    let mut joints: Vec<_> = (0..n).map(|i| chars.roots[i].world_joints(layout, chars.pose(i))).collect();
    for k in 1..=success_end.max(back_end) {
        chars.random_walk_step(model, &mut rng);
        for i in 0..n {
            if diverged[i] {
                continue;
            }
            let pose = chars.pose(i);
            if character_diverged(sk, layout, pose, &chars.roots[i]) {
                diverged[i] = true;
                continue;
            }
            let now = chars.roots[i].world_joints(layout, pose);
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
    Outcome {
        succeeded: (0..n).filter(|&i| ok(i) && shown[i].is_some()).count(),
        back_to_locomotion: (0..n).filter(|&i| ok(i) && back[i]).count(),
        diverged: diverged.iter().filter(|&&d| d).count(),
        seconds_to_signature: (0..n).filter(|&i| ok(i)).filter_map(|i| shown[i]).map(|k| k as f32 / fps).collect(),
        skate_cm: mean_skate_cm(&foot_steps, SKATE_HEIGHT),
    }
}

fn median(mut v: Vec<f32>) -> Option<f32> {
    v.sort_by(f32::total_cmp);
    (!v.is_empty()).then(|| quantile(&v, 0.5))
}

/// The evaluation of every action type that has a [`Signature`], as JSON.
pub fn evaluate(model: &MotionModel, data: &Dataset, triggers: usize, steps: usize, seed: u64) -> Result<Value> {
    let types = &model.info.config.motion_types;
    if types.is_empty() {
        bail!("the model has no motion types: train it on an import with --motion-types");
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
        let o = trigger(model, data.fps, &feet, t, &sig, &starts, steps, seed.wrapping_add(t as u64));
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
        "driver": "random walk",
        "definitions": {
            "trigger": format!("from a captured locomotion frame, {WARM_UP_S} s of random walk, then the type forced for the forced steps"),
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
    let v = evaluate(&model, &data, args.triggers, args.steps, args.seed)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("actions forced for {} steps, {} triggers each, under the random walk:", args.steps, args.triggers);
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
