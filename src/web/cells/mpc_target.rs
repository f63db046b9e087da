//! Sampling-based control cell (paper §4.2) on the Target task: N rollouts of H steps, the best
//! rollout's first latent is applied, replanning every step. Click the ground to move the target.
//!
//! Planning runs here (one thread) or in Web Workers (web/worker.js): a leader worker keeps its
//! own cell and runs the control loop without the page's thread in it — `plan_request` packs
//! the state, the leader and its followers each run [`mpc_rollouts`] on a share of the samples,
//! `apply_rollouts` merges them — and the page's cell takes each step with `sync`.

use super::policy_run::TRAIL;
use crate::character::Root;
use crate::controller::mpc::{best, pack_state, rollout_latents, rollouts, score, unpack_state, Plan, Rollouts};
use crate::controller::Characters;
use crate::dataset::Dataset;
use crate::divergence::{character_diverged, restart_root};
use crate::model::{MotionModel, Precision};
use crate::pose::PoseLayout;
use crate::recording::Recording;
use crate::task::Target;
use crate::web::meter::StepRate;
use crate::web::view::{cell_view_methods, View};
use crate::web::{draw, js_err, model_and_clips, new_take, now_ms, start_pose, take_bvh, Clips, Model};
use glam::Vec2;
use js_sys::{Array, Float32Array};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use std::collections::VecDeque;
use std::rc::Rc;
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

/// The paper's planner: N = 200 samples, horizon H = 4.
const SAMPLES: usize = 200;
const HORIZON: usize = 4;
/// Upper ends of the page's N and H sliders (app.js sets them from here).
const MAX_SAMPLES: usize = 400;
const MAX_HORIZON: usize = 12;
/// Rollouts in 16-bit integers by default (the applied step is f32): docs/benchmarks.md has the
/// speed and the planner's success against f32.
const INT16_ROLLOUTS: bool = true;
/// The first target: about 7 m ahead and to the left of the start, in view of the default camera.
const FIRST_TARGET: Vec2 = Vec2::new(4.0, 6.0);
/// New targets stay this close to the character, so one view frames both; the paper's arena
/// (36 × 24 m) would often put them out of sight. The policy cells do the same.
pub(crate) const RESPAWN_RANGE: f32 = 8.0;

/// How far towards the target (m) the camera looks from the character.
const FOLLOW_LEAD: f32 = 1.5;
/// The sampled rollouts' colour (the browser test looks for it).
const ROLLOUT_COLOUR: &str = "rgba(44,160,44,0.75)";

#[wasm_bindgen]
pub struct MpcTargetCell {
    model: Rc<MotionModel>,
    clips: Rc<Dataset>,
    chars: Characters,
    task: Target,
    rng: SmallRng,
    plan: Plan,
    last: Vec<Rollouts>,
    trail: VecDeque<Vec2>,
    rate: StepRate,
    steps: u64,
    reached: u32,
    /// Characters reset because their pose diverged ([`crate::divergence`]).
    resets: u32,
    view: View,
    /// The character's last seconds, for BVH download.
    take: Recording,
}

fn precision(int16: bool) -> Precision {
    if int16 {
        Precision::Int16
    } else {
        Precision::F32
    }
}

/// `n` rollouts of `horizon` steps is a plan the page offers.
fn check_plan(n: usize, horizon: usize) -> Result<(), JsError> {
    if !(1..=MAX_SAMPLES).contains(&n) || !(1..=MAX_HORIZON).contains(&horizon) {
        return Err(JsError::new(&format!("{n} rollouts of {horizon} steps: expected 1–{MAX_SAMPLES} of 1–{MAX_HORIZON}")));
    }
    Ok(())
}

/// Worker entry point: `n` rollouts of `horizon` steps (in 16-bit integers where `int16`) for
/// the state packed by `plan_request`.
#[wasm_bindgen]
pub fn mpc_rollouts(model: &Model, request: &[f32], n: usize, horizon: usize, int16: bool, seed: u32) -> Result<Vec<f32>, JsError> {
    check_plan(n, horizon)?;
    let (pose, root, target) = unpack_state(request, model.0.frame_size()).map_err(js_err)?;
    let task = Target { target, ..Target::default() };
    let mut rng = SmallRng::seed_from_u64(seed as u64);
    Ok(rollouts(&model.0, pose, root, &task, Plan { samples: n, horizon, precision: precision(int16) }, &mut rng).pack())
}

/// The decoder's inputs for `n` rollouts of `horizon` steps decoded elsewhere (WebGPU,
/// web/gpu.js) from the state packed by `plan_request`: the pose, normalised (F numbers), then
/// the latents, `horizon × n × Z`. With the same seed, the latents [`mpc_rollouts`] draws.
#[wasm_bindgen]
pub fn mpc_decoder_inputs(model: &Model, request: &[f32], n: usize, horizon: usize, seed: u32) -> Result<Vec<f32>, JsError> {
    check_plan(n, horizon)?;
    let (pose, _, _) = unpack_state(request, model.0.frame_size()).map_err(js_err)?;
    let mut inputs = pose.to_vec();
    model.0.info.norm.normalise(&mut inputs);
    inputs.extend(rollout_latents(&mut SmallRng::seed_from_u64(seed as u64), n, horizon, model.0.latent_size()));
    Ok(inputs)
}

/// A share of rollouts decoded elsewhere, scored: `inputs` as [`mpc_decoder_inputs`] gave them,
/// `velocities` the normalised root velocities (the first 3 features) of every step's decoded
/// poses, `horizon × n × 3`. Packed as [`mpc_rollouts`] packs its share.
#[wasm_bindgen]
pub fn mpc_score_rollouts(
    model: &Model,
    request: &[f32],
    inputs: &[f32],
    velocities: &[f32],
    n: usize,
    horizon: usize,
) -> Result<Vec<f32>, JsError> {
    check_plan(n, horizon)?;
    let (m, rv) = (&model.0, PoseLayout::ROOT_VELOCITY.len());
    let (_, root, target) = unpack_state(request, m.frame_size()).map_err(js_err)?;
    let (f, latents) = (m.frame_size(), horizon * n * m.latent_size());
    if inputs.len() != f + latents || velocities.len() != horizon * n * rv {
        return Err(JsError::new(&format!(
            "{} decoder inputs and {} root velocities for {n} rollouts of {horizon} steps: expected {} and {}",
            inputs.len(),
            velocities.len(),
            f + latents,
            horizon * n * rv
        )));
    }
    let mut v = velocities.to_vec();
    m.info.norm.denormalise_leading(&mut v, rv);
    let task = Target { target, ..Target::default() };
    Ok(score(&task, root, &inputs[f..], &v, n, horizon).pack())
}

fn unpack_shares(shares: &Array, zdim: usize) -> Result<Vec<Rollouts>, JsError> {
    shares
        .iter()
        .map(|a| Rollouts::unpack(&Float32Array::new(&a).to_vec(), zdim).ok_or_else(|| JsError::new("malformed rollout share")))
        .collect()
}

#[wasm_bindgen]
impl MpcTargetCell {
    #[wasm_bindgen(constructor)]
    pub fn new(model: &Model, clips: &Clips, seed: u32) -> Result<MpcTargetCell, JsError> {
        let (model, clips) = model_and_clips(model, clips)?;
        let mut c = MpcTargetCell {
            chars: Characters::new(&model, &[start_pose(&clips)], vec![Root::default()]),
            take: new_take(&clips),
            model,
            clips,
            task: Target { target: FIRST_TARGET, respawn_range: RESPAWN_RANGE, ..Target::default() },
            rng: SmallRng::seed_from_u64(seed as u64),
            plan: Plan { samples: SAMPLES, horizon: HORIZON, precision: precision(INT16_ROLLOUTS) },
            last: Vec::new(),
            trail: VecDeque::new(),
            rate: StepRate::default(),
            steps: 0,
            reached: 0,
            resets: 0,
            view: View::default(),
        };
        c.reset();
        Ok(c)
    }

    /// Restart at the arena centre from a running start pose (a third into the first clip).
    pub fn reset(&mut self) {
        self.restart_at(Root::default());
        self.trail.clear();
        self.last.clear();
        self.steps = 0;
    }

    /// The start pose at `root`.
    fn restart_at(&mut self, root: Root) {
        let pose = start_pose(&self.clips);
        self.chars = Characters::new(&self.model, &[pose], vec![root]);
        // The take restarts with the next control step's pose.
        self.take.clear();
    }

    /// The character's last `seconds` as a BVH file.
    pub fn bvh(&self, seconds: f32) -> Result<String, JsError> {
        take_bvh(&self.take, &self.model, &self.clips, seconds)
    }

    pub fn set_samples(&mut self, n: usize) {
        self.plan.samples = n.clamp(1, MAX_SAMPLES);
    }

    pub fn set_horizon(&mut self, h: usize) {
        self.plan.horizon = h.clamp(1, MAX_HORIZON);
    }

    /// Plan with rollouts in 16-bit integers (else f32).
    pub fn set_int16(&mut self, on: bool) {
        self.plan.precision = precision(on);
    }

    pub fn int16(&self) -> bool {
        self.plan.precision == Precision::Int16
    }

    pub fn max_samples() -> usize {
        MAX_SAMPLES
    }

    pub fn max_horizon() -> usize {
        MAX_HORIZON
    }

    pub fn samples(&self) -> usize {
        self.plan.samples
    }

    pub fn horizon(&self) -> usize {
        self.plan.horizon
    }

    /// Move the target to the ground point under canvas pixel `(x, y)`.
    pub fn click(&mut self, x: f32, y: f32) -> bool {
        match self.view.ground_at(x, y) {
            Some(p) => {
                self.task.set_target(p);
                true
            }
            None => false,
        }
    }

    /// Root position (x, z) and heading.
    pub fn root(&self) -> Vec<f32> {
        let r = self.chars.roots[0];
        vec![r.position.x, r.position.y, r.heading]
    }

    pub fn target(&self) -> Vec<f32> {
        self.task.target.to_array().to_vec()
    }

    pub fn distance(&self) -> f32 {
        self.task.distance(&self.chars.roots[0])
    }

    pub fn reached(&self) -> u32 {
        self.reached
    }

    pub fn resets(&self) -> u32 {
        self.resets
    }

    /// Control steps applied over the last second.
    pub fn steps_per_second(&self) -> f64 {
        self.rate.per_second()
    }

    /// The current state for workers: pose, root (x, z, heading), target (x, z).
    pub fn plan_request(&self) -> Vec<f32> {
        pack_state(self.chars.pose(0), self.chars.roots[0], self.task.target)
    }

    /// Merge the workers' shares (arrays from [`mpc_rollouts`]) and apply the best first latent.
    pub fn apply_rollouts(&mut self, shares: Array) -> Result<(), JsError> {
        let shares = unpack_shares(&shares, self.model.latent_size())?;
        self.apply(shares);
        Ok(())
    }

    /// Take over a state from another instance (`plan_request`'s packing, targets reached and
    /// the shares it planned with) as one control step: the page shows what its planning
    /// worker computed, and a new planning worker starts from what the page shows.
    pub fn sync(&mut self, state: &[f32], reached: u32, resets: u32, shares: Array) -> Result<(), JsError> {
        let (pose, root, target) = unpack_state(state, self.model.frame_size()).map_err(js_err)?;
        let shares = unpack_shares(&shares, self.model.latent_size())?;
        self.chars = Characters::new(&self.model, &[pose], vec![root]);
        self.task.target = target;
        self.reached = reached;
        self.resets = resets;
        self.record_step(shares);
        Ok(())
    }

    /// One control step planned on this thread.
    pub fn step(&mut self) {
        let seed = self.rng.random();
        let mut rng = SmallRng::seed_from_u64(seed);
        let r = rollouts(&self.model, self.chars.pose(0), self.chars.roots[0], &self.task, self.plan, &mut rng);
        self.apply(vec![r]);
    }

    fn apply(&mut self, shares: Vec<Rollouts>) {
        // No best rollout means every one diverged: the state itself is broken, and is reset below.
        let planned = best(&shares, self.model.latent_size());
        if let Some((_, z)) = &planned {
            self.chars.step(&self.model, z);
        }
        let (m, root) = (&self.model.info, self.chars.roots[0]);
        if planned.is_none() || character_diverged(&m.skeleton, &m.layout, self.chars.pose(0), &root) {
            self.restart_at(restart_root(root));
            self.resets += 1;
        }
        let root = self.chars.roots[0];
        if self.task.reached(&root) {
            // As in the paper's task: a new target once this one is reached.
            self.reached += 1;
            self.task.respawn(&root, &mut self.rng);
        }
        self.record_step(shares);
    }

    /// Bookkeeping after the character moved: trail, step rate, the rollouts to draw.
    fn record_step(&mut self, shares: Vec<Rollouts>) {
        self.take.push(self.chars.roots[0], self.chars.pose(0));
        self.trail.push_back(self.chars.roots[0].position);
        if self.trail.len() > TRAIL {
            self.trail.pop_front();
        }
        self.rate.record(now_ms());
        self.last = shares;
        self.steps += 1;
    }

    pub fn draw(&mut self, ctx: &CanvasRenderingContext2d, width: f32, height: f32) {
        let root = self.chars.roots[0];
        // The camera leads towards the target but keeps the character in the picture.
        let lead = (self.task.target - root.position).clamp_length_max(FOLLOW_LEAD);
        let proj = self.view.begin(ctx, width, height, root.position + lead);
        draw::ground_marker(ctx, &proj, self.task.target, self.task.reach_radius, "rgba(214,39,40,0.35)");
        draw::ground_marker(ctx, &proj, self.task.target, 0.08, "#d62728");
        let trail: Vec<Vec2> = self.trail.iter().copied().collect();
        draw::ground_path(ctx, &proj, &trail, "rgba(0,0,0,0.3)", 1.5);
        let joints = root.world_joints(&self.model.info.layout, self.chars.pose(0));
        draw::shadow(ctx, &proj, &joints);
        draw::skeleton(ctx, &proj, &self.model.info.skeleton, &joints, 0);
        // The sampled root rollouts, over the character: they start under its feet and reach only
        // H frames ahead (a few centimetres per frame), so the legs would hide most of them. A dot
        // marks where each ends, which a line that short barely shows.
        let paths = || self.last.iter().flat_map(|r| r.paths.chunks_exact(r.horizon + 1));
        draw::ground_paths(ctx, &proj, paths(), ROLLOUT_COLOUR, 2.0);
        draw::ground_dots(ctx, &proj, paths().filter_map(|p| p.last().copied()), ROLLOUT_COLOUR, 2.5);
    }
}

cell_view_methods!(MpcTargetCell);
