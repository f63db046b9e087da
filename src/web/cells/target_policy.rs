//! Target policy cell (paper §6.1): the learned Target controller walks to a target the visitor
//! places with a click. The policy trained without the energy penalty can run beside the one
//! with it, each with its own target and live energy E and foot skate (the paper's Figure 7).

use super::mpc_target::RESPAWN_RANGE;
use super::policy_run::PolicyRun;
use crate::character::Root;
use crate::model::MotionModel;
use crate::task::{Target, FPS};
use crate::web::view::{cell_view_methods, View};
use crate::web::{draw, model_and_clips, Clips, Model, PolicyFile};
use glam::Vec2;
use rand::rngs::SmallRng;
use rand::SeedableRng;
use std::rc::Rc;
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

/// The first target: 5 m ahead and a little to the left of the start.
const FIRST_TARGET: Vec2 = Vec2::new(2.0, 5.0);
/// The camera frames character and target from a little farther than the other cells.
const CAMERA_DISTANCE: f32 = 7.0;

/// One policy with its character and what it achieved since the last reset.
struct Runner {
    label: String,
    run: PolicyRun<Target>,
    /// Seconds each reached target took, and frames since the last one appeared.
    times: Vec<f32>,
    since: u32,
}

#[wasm_bindgen]
pub struct TargetPolicyCell {
    model: Rc<MotionModel>,
    clips: Clips,
    runners: Vec<Runner>,
    /// The one runner that steps and draws, or `None`: all of them side by side.
    only: Option<usize>,
    respawn: bool,
    rng: SmallRng,
    view: View,
    steps: u64,
}

impl TargetPolicyCell {
    fn shown(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.runners.len()).filter(move |&k| self.only.is_none_or(|o| o == k) || self.runners.len() == 1)
    }

    fn first_shown(&self) -> &Runner {
        &self.runners[self.shown().next().unwrap_or(0)]
    }
}

#[wasm_bindgen]
impl TargetPolicyCell {
    #[wasm_bindgen(constructor)]
    pub fn new(model: &Model, clips: &Clips, policy: &PolicyFile, label: &str, seed: u32) -> Result<TargetPolicyCell, JsError> {
        let (model, _) = model_and_clips(model, clips)?;
        let mut c = TargetPolicyCell {
            model,
            clips: clips.clone(),
            runners: Vec::new(),
            only: Some(0),
            respawn: true,
            rng: SmallRng::seed_from_u64(seed as u64),
            view: View::default(),
            steps: 0,
        };
        c.view.camera.distance = CAMERA_DISTANCE;
        c.add_policy(policy, label, seed)?;
        Ok(c)
    }

    /// Another policy for the same task (the one without the energy penalty), shown by `set_mode`.
    pub fn add_policy(&mut self, policy: &PolicyFile, label: &str, seed: u32) -> Result<(), JsError> {
        let task = Target { respawn_range: RESPAWN_RANGE, respawn_on_reach: self.respawn, ..Target::default() };
        let run = PolicyRun::new(self.model.clone(), self.clips.clone(), policy, task, None, 1, seed as u64 + self.runners.len() as u64)?;
        self.runners.push(Runner { label: label.into(), run, times: Vec::new(), since: 0 });
        self.reset();
        Ok(())
    }

    /// The page's select: a policy's index (0 the first, 1 the second), or any larger number for
    /// all of them side by side.
    pub fn set_mode(&mut self, mode: usize) {
        self.only = (mode < self.runners.len()).then_some(mode);
        self.reset();
    }

    /// A reached target moves on at once (the paper) or stays until the visitor moves it.
    pub fn set_respawn(&mut self, on: bool) {
        self.respawn = on;
        for r in &mut self.runners {
            r.run.envs.tasks[0].respawn_on_reach = on;
        }
    }

    /// Every character restarts at the origin from a running start pose, facing +z, the first
    /// target ahead of it; side by side when both run.
    pub fn reset(&mut self) {
        let shown: Vec<usize> = self.shown().collect();
        for (slot, &k) in shown.iter().enumerate() {
            let x = if shown.len() > 1 { 0.75 - 1.5 * slot as f32 } else { 0.0 };
            let r = &mut self.runners[k];
            r.run.place(&[Root::new(Vec2::new(x, 0.0), 0.0)]);
            r.run.envs.tasks[0].set_target(FIRST_TARGET + Vec2::new(x, 0.0));
            r.times.clear();
            r.since = 0;
        }
        self.steps = 0;
    }

    pub fn step(&mut self) -> Result<(), JsError> {
        let shown: Vec<usize> = self.shown().collect();
        for k in shown {
            let r = &mut self.runners[k];
            let before = r.run.envs.tasks[0].reached_count;
            r.run.step()?;
            r.since += 1;
            if r.run.envs.tasks[0].reached_count > before {
                r.times.push(r.since as f32 / FPS);
                r.since = 0;
            }
        }
        self.steps += 1;
        Ok(())
    }

    /// Move every shown character's target to the ground point under canvas pixel `(x, y)`.
    pub fn click(&mut self, x: f32, y: f32) -> bool {
        let Some(p) = self.view.ground_at(x, y) else { return false };
        let shown: Vec<usize> = self.shown().collect();
        for k in shown {
            let r = &mut self.runners[k];
            r.run.envs.tasks[0].set_target(p);
            r.since = 0;
        }
        true
    }

    /// A new target for every shown character, drawn as the task draws them.
    pub fn new_target(&mut self) {
        let shown: Vec<usize> = self.shown().collect();
        for k in shown {
            let r = &mut self.runners[k];
            let root = r.run.root(0);
            r.run.envs.tasks[0].respawn(&root, &mut self.rng);
            r.since = 0;
        }
    }

    /// The policies shown (indices for the getters below).
    pub fn shown_policies(&self) -> Vec<u32> {
        self.shown().map(|k| k as u32).collect()
    }

    pub fn label(&self, k: usize) -> String {
        self.runners[k].label.clone()
    }

    /// Policy `k`'s targets reached, and its mean seconds per target once there is one.
    pub fn reached(&self, k: usize) -> usize {
        self.runners[k].run.envs.tasks[0].reached_count
    }

    pub fn seconds_per_target(&self, k: usize) -> Option<f32> {
        let t = &self.runners[k].times;
        (!t.is_empty()).then(|| t.iter().sum::<f32>() / t.len() as f32)
    }

    /// Policy `k`'s character: its distance to its target (m), the target and the root (x, z, heading).
    pub fn distance(&self, k: usize) -> f32 {
        let r = &self.runners[k].run;
        r.envs.tasks[0].distance(&r.root(0))
    }

    pub fn target_of(&self, k: usize) -> Vec<f32> {
        self.runners[k].run.envs.tasks[0].target.to_array().to_vec()
    }

    pub fn root_of(&self, k: usize) -> Vec<f32> {
        let r = self.runners[k].run.root(0);
        vec![r.position.x, r.position.y, r.heading]
    }

    /// Policy `k`'s energy E and foot skate over the mocap's, over the last 5 s.
    pub fn energy(&self, k: usize) -> Option<f32> {
        self.runners[k].run.energy(0)
    }

    pub fn skate_over_mocap(&self, k: usize) -> Option<f32> {
        self.runners[k].run.skate_over_mocap(0)
    }

    /// Policy `k`'s characters reset after a diverged pose.
    pub fn diverged(&self, k: usize) -> usize {
        self.runners[k].run.envs.diverged
    }

    pub fn steps_per_second(&self) -> f64 {
        self.first_shown().run.rate.per_second()
    }

    /// The first shown character's last `seconds` as a BVH file.
    pub fn bvh(&self, seconds: f32) -> Result<String, JsError> {
        self.first_shown().run.bvh(seconds)
    }

    /// The first shown character's pose (feature units), for the value-function cell.
    pub fn pose(&self) -> Vec<f32> {
        self.first_shown().run.envs.chars.pose(0).to_vec()
    }

    /// Its target in its root space (x left, y forward), metres.
    pub fn local_target(&self) -> Vec<f32> {
        let r = self.first_shown();
        r.run.envs.tasks[0].local_target(&r.run.root(0)).to_array().to_vec()
    }

    pub fn draw(&mut self, ctx: &CanvasRenderingContext2d, width: f32, height: f32) {
        let r = self.first_shown();
        let focus = (r.run.root(0).position + r.run.envs.tasks[0].target) * 0.5;
        let proj = self.view.begin(ctx, width, height, focus);
        let shown: Vec<usize> = self.shown().collect();
        for &k in &shown {
            let t = &self.runners[k].run.envs.tasks[0];
            let c = draw::PALETTE[k].0;
            draw::ground_marker(ctx, &proj, t.target, t.reach_radius, &format!("rgba({},{},{},0.3)", c[0], c[1], c[2]));
            draw::ground_marker(ctx, &proj, t.target, 0.08, &draw::css(c, 1.0));
        }
        for &k in &shown {
            self.runners[k].run.draw(ctx, &proj, k);
        }
    }
}

cell_view_methods!(TargetPolicyCell);
