//! Variations (paper §6.3, Figure 9 right): several characters from the same start with the same
//! policy, each step taking a random action with probability p; their paths to the same targets
//! spread out. Here on the Target policy: all characters share the target, and the first to reach
//! it brings the next one for all.

use super::mpc_target::RESPAWN_RANGE;
use super::policy_run::{policy_cell_methods, PolicyRun};
use crate::character::Root;
use crate::model::MotionModel;
use crate::task::Target;
use crate::web::view::{cell_view_methods, View};
use crate::web::{draw, model_and_clips, Clips, Model, PolicyFile};
use glam::Vec2;
use rand::rngs::SmallRng;
use rand::SeedableRng;
use std::rc::Rc;
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

/// Characters at the start and the slider's range; the paper's p.
const COUNT: usize = 4;
const MAX_COUNT: usize = 8;
const P_RANDOM: f32 = 0.2;
const FIRST_TARGET: Vec2 = Vec2::new(-3.0, 7.0);
const CAMERA_DISTANCE: f32 = 9.0;

#[wasm_bindgen]
pub struct VariationsCell {
    policy: PolicyFile,
    run: PolicyRun<Target>,
    p_random: f32,
    rng: SmallRng,
    seed: u64,
    view: View,
    steps: u64,
}

#[wasm_bindgen]
impl VariationsCell {
    #[wasm_bindgen(constructor)]
    pub fn new(model: &Model, clips: &Clips, policy: &PolicyFile, seed: u32) -> Result<VariationsCell, JsError> {
        let (model, _) = model_and_clips(model, clips)?;
        let run = Self::run(model, clips.clone(), policy, COUNT, seed as u64)?;
        let mut c = VariationsCell {
            policy: policy.clone(),
            run,
            p_random: P_RANDOM,
            rng: SmallRng::seed_from_u64(seed as u64),
            seed: seed as u64,
            view: View::default(),
            steps: 0,
        };
        c.view.camera.distance = CAMERA_DISTANCE;
        c.reset();
        Ok(c)
    }

    fn run(model: Rc<MotionModel>, clips: Clips, policy: &PolicyFile, n: usize, seed: u64) -> Result<PolicyRun<Target>, JsError> {
        let task = Target { respawn_on_reach: false, ..Target::default() };
        PolicyRun::new(model, clips, policy, task, None, n, seed)
    }

    pub fn set_count(&mut self, n: usize) -> Result<(), JsError> {
        self.run = Self::run(self.run.model.clone(), self.run.clips.clone(), &self.policy, n.clamp(1, MAX_COUNT), self.seed)?;
        self.reset();
        Ok(())
    }

    pub fn count(&self) -> usize {
        self.run.characters()
    }

    pub fn max_count() -> usize {
        MAX_COUNT
    }

    /// Probability of a random action per character and step (the paper: 0.2).
    pub fn set_probability(&mut self, p: f32) {
        self.p_random = p.clamp(0.0, 1.0);
        self.run.p_random = self.p_random;
    }

    pub fn probability(&self) -> f32 {
        self.p_random
    }

    /// All characters at the origin in the same pose, the first target ahead.
    pub fn reset(&mut self) {
        self.run.place(&vec![Root::default(); self.run.characters()]);
        self.run.p_random = self.p_random;
        self.set_target(FIRST_TARGET);
        self.steps = 0;
    }

    fn set_target(&mut self, p: Vec2) {
        for t in &mut self.run.envs.tasks {
            t.set_target(p);
        }
    }

    pub fn step(&mut self) -> Result<(), JsError> {
        let before: usize = self.run.envs.tasks.iter().map(|t| t.reached_count).sum();
        self.run.step()?;
        if self.run.envs.tasks.iter().map(|t| t.reached_count).sum::<usize>() > before {
            // A new target within range of the characters' centre, the same for all.
            let centre = self.run.envs.chars.roots.iter().map(|r| r.position).sum::<Vec2>() / self.run.characters() as f32;
            let mut t = Target { respawn_range: RESPAWN_RANGE, ..self.run.envs.tasks[0].clone() };
            t.respawn(&Root::new(centre, 0.0), &mut self.rng);
            self.set_target(t.target);
        }
        self.steps += 1;
        Ok(())
    }

    /// Move the shared target to the ground point under canvas pixel `(x, y)`.
    pub fn click(&mut self, x: f32, y: f32) -> bool {
        match self.view.ground_at(x, y) {
            Some(p) => {
                self.set_target(p);
                true
            }
            None => false,
        }
    }

    /// Every character's root position, `[x0, z0, x1, z1, …]`.
    pub fn roots(&self) -> Vec<f32> {
        self.run.envs.chars.roots.iter().flat_map(|r| r.position.to_array()).collect()
    }

    /// Targets reached by all characters together.
    pub fn reached(&self) -> usize {
        self.run.envs.tasks.iter().map(|t| t.reached_count).sum()
    }

    pub fn draw(&mut self, ctx: &CanvasRenderingContext2d, width: f32, height: f32) {
        let n = self.run.characters() as f32;
        let centre = self.run.envs.chars.roots.iter().map(|r| r.position).sum::<Vec2>() / n;
        let target = self.run.envs.tasks[0].target;
        let proj = self.view.begin(ctx, width, height, (centre + target) * 0.5);
        draw::ground_marker(ctx, &proj, target, self.run.envs.tasks[0].reach_radius, "rgba(214,39,40,0.3)");
        draw::ground_marker(ctx, &proj, target, 0.08, "#d62728");
        self.run.draw(ctx, &proj, 0);
    }
}

cell_view_methods!(VariationsCell);
policy_cell_methods!(VariationsCell);
