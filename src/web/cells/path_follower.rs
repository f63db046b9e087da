//! Path follower cell (paper §6.3, Figure 9): the learned policy chases a target moving along the
//! figure 8 it was trained on, or along a path the visitor draws on the ground; its trail against
//! the path, and the paper's variations (several characters, random actions with probability p).

use super::policy_run::{policy_cell_methods, PolicyRun, METER_FRAMES};
use crate::task::path::{Path, GAP, POINTS};
use crate::task::{PathFollower, FPS};
use crate::web::meter::Rolling;
use crate::web::view::{cell_view_methods, View};
use crate::web::{draw, model_and_clips, Clips, Model, PolicyFile};
use glam::Vec2;
use std::sync::Arc;
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

/// Characters of the variations and the paper's p.
const VARIATIONS: usize = 4;
const P_RANDOM: f32 = 0.2;
/// The speed multiplier's range.
const RATES: (f32, f32) = (0.25, 2.0);
/// A drawn point closer than this to the last is dropped (m).
const PEN_STEP: f32 = 0.2;
/// The top-down view of drawing: the camera's height above the ground (m).
const DRAWING_DISTANCE: f32 = 40.0;

#[wasm_bindgen]
pub struct PathFollowerCell {
    policy: PolicyFile,
    run: PolicyRun<PathFollower>,
    path: Arc<Path>,
    /// The drawn path's speed: the figure 8's mean.
    trained_speed: f32,
    rate: f32,
    variations: bool,
    /// Points of a path being drawn; `Some` while drawing is on.
    drawing: Option<Vec<Vec2>>,
    pen: bool,
    /// Character 0's distance to the path: the last seconds, and the sum since the reset.
    near: Rolling,
    near_sum: f64,
    seed: u64,
    view: View,
    steps: u64,
}

#[wasm_bindgen]
impl PathFollowerCell {
    #[wasm_bindgen(constructor)]
    pub fn new(model: &Model, clips: &Clips, policy: &PolicyFile, seed: u32) -> Result<PathFollowerCell, JsError> {
        let (model, _) = model_and_clips(model, clips)?;
        let task = PathFollower::default();
        let run = PolicyRun::new(model, clips.clone(), policy, task.clone(), None, 1, seed as u64)?;
        let mut c = PathFollowerCell {
            policy: policy.clone(),
            run,
            trained_speed: task.path.mean_speed(),
            path: task.path,
            rate: 1.0,
            variations: false,
            drawing: None,
            pen: false,
            near: Rolling::new(METER_FRAMES),
            near_sum: 0.0,
            seed: seed as u64,
            view: View::default(),
            steps: 0,
        };
        c.view.camera.distance = 9.0;
        c.reset();
        Ok(c)
    }

    /// Every character at the path's start, facing along it, the path's clock at 0.
    pub fn reset(&mut self) {
        let roots: Vec<_> = self.run.envs.tasks.iter_mut().map(|t| t.start_at(0.0)).collect();
        self.run.place(&roots);
        self.run.p_random = if self.variations { P_RANDOM } else { 0.0 };
        self.near.clear();
        self.near_sum = 0.0;
        self.steps = 0;
    }

    fn restart(&mut self) -> Result<(), JsError> {
        let task = PathFollower { path: self.path.clone(), rate: self.rate, ..PathFollower::default() };
        let n = if self.variations { VARIATIONS } else { 1 };
        self.run = PolicyRun::new(self.run.model.clone(), self.run.clips.clone(), &self.policy, task, None, n, self.seed)?;
        self.reset();
        Ok(())
    }

    /// One character, or the paper's variations: four from the same start, each step taking a
    /// random action (a prior sample z ~ N(0, I)) with probability 0.2.
    pub fn set_variations(&mut self, on: bool) -> Result<(), JsError> {
        self.variations = on;
        self.restart()
    }

    /// The target's speed as a multiple of the path's (the policy was trained at 1).
    pub fn set_rate(&mut self, rate: f32) {
        self.rate = rate.clamp(RATES.0, RATES.1);
        for t in &mut self.run.envs.tasks {
            t.rate = self.rate;
        }
    }

    pub fn rate_range() -> Vec<f32> {
        vec![RATES.0, RATES.1]
    }

    /// Back to the trained figure 8.
    pub fn use_figure_eight(&mut self) -> Result<(), JsError> {
        self.path = PathFollower::default().path;
        self.restart()
    }

    /// Drawing on: the view looks straight down and drags draw a path on the ground.
    pub fn set_drawing(&mut self, on: bool) {
        self.drawing = on.then(Vec::new);
        self.pen = false;
        if on {
            self.view.follow = false;
            let c = &mut self.view.camera;
            (c.yaw, c.pitch, c.distance) = (0.0, 1.5, DRAWING_DISTANCE);
            c.target = glam::Vec3::new(0.0, 0.0, 0.0);
        }
    }

    pub fn drawing(&self) -> bool {
        self.drawing.is_some()
    }

    /// A drag starts a new path at canvas pixel `(x, y)`.
    pub fn pen_down(&mut self, x: f32, y: f32) {
        if let Some(d) = &mut self.drawing {
            d.clear();
            self.pen = true;
            self.pen_move(x, y);
        }
    }

    pub fn pen_move(&mut self, x: f32, y: f32) {
        let p = self.view.ground_at(x, y);
        if let (Some(d), Some(p), true) = (&mut self.drawing, p, self.pen) {
            if d.last().is_none_or(|l| l.distance(p) >= PEN_STEP) {
                d.push(p);
            }
        }
    }

    /// The drag ended: the drawing, closed back to its start and resampled to the trained
    /// speed, becomes the path. Returns why not when it cannot (empty: it did).
    pub fn pen_up(&mut self) -> Result<String, JsError> {
        self.pen = false;
        let Some(points) = self.drawing.as_ref() else { return Ok(String::new()) };
        match Path::resampled(points, self.trained_speed) {
            Some(p) => {
                self.path = Arc::new(p);
                self.drawing = Some(Vec::new());
                self.restart()?;
                Ok(String::new())
            }
            None => Ok("draw a longer path (at least 2 m)".into()),
        }
    }

    pub fn step(&mut self) -> Result<(), JsError> {
        self.run.step()?;
        let d = self.path.distance(self.run.root(0).position);
        self.near.push(d);
        self.near_sum += d as f64;
        self.steps += 1;
        Ok(())
    }

    /// Character 0's distance to the path (m) over the last 5 s, and since the reset.
    pub fn path_distance(&self) -> Option<f32> {
        self.near.mean()
    }

    pub fn mean_path_distance(&self) -> Option<f64> {
        (self.steps > 0).then(|| self.near_sum / self.steps as f64)
    }

    /// Character 0's distance to the moving target (m), and the share of frames within 2 ft of it.
    pub fn target_distance(&self) -> f32 {
        self.run.envs.tasks[0].distance(&self.run.root(0))
    }

    pub fn within_reach(&self) -> Option<f64> {
        (self.steps > 0).then(|| self.run.envs.tasks[0].on_target as f64 / self.steps as f64)
    }

    /// Seconds per lap at the trained pace, and the target's mean speed at this rate (m/s).
    pub fn path_seconds(&self) -> f32 {
        self.path.len() as f32 / FPS
    }

    pub fn path_speed(&self) -> f32 {
        self.path.mean_speed() * self.rate
    }

    /// The speed multiplier.
    pub fn rate(&self) -> f32 {
        self.rate
    }

    pub fn characters(&self) -> usize {
        self.run.characters()
    }

    /// Character 0's energy E and foot skate over the mocap's, over the last 5 s.
    pub fn energy(&self) -> Option<f32> {
        self.run.energy(0)
    }

    pub fn skate_over_mocap(&self) -> Option<f32> {
        self.run.skate_over_mocap(0)
    }

    pub fn draw(&mut self, ctx: &CanvasRenderingContext2d, width: f32, height: f32) {
        let n = self.run.characters() as f32;
        let centre = self.run.envs.chars.roots.iter().map(|r| r.position).sum::<Vec2>() / n;
        let proj = self.view.begin(ctx, width, height, centre);
        let mut loop_: Vec<Vec2> = self.path.samples().to_vec();
        loop_.extend(loop_.first().copied());
        draw::ground_path(ctx, &proj, &loop_, "rgba(31,119,180,0.8)", 2.0);
        let t = &self.run.envs.tasks[0];
        for k in 1..POINTS {
            draw::ground_marker(ctx, &proj, t.ahead(GAP * k as f32), 0.06, "rgba(31,119,180,0.9)");
        }
        draw::ground_marker(ctx, &proj, t.target(), t.reach_radius, "rgba(214,39,40,0.25)");
        draw::ground_marker(ctx, &proj, t.target(), 0.08, "#d62728");
        if let Some(d) = &self.drawing {
            draw::ground_path(ctx, &proj, d, "#555", 2.0);
        }
        self.run.draw(ctx, &proj, 1);
    }
}

cell_view_methods!(PathFollowerCell);
policy_cell_methods!(PathFollowerCell);
