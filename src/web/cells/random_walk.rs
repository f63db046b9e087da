//! Random walk cell (paper §4.1): N characters from one start frame, a fresh z ~ N(0, I) per
//! character per step; root trajectories against the mocap's own, the walks' speeds against the
//! mocap's (does the model keep the data's walks and runs?), and the expert gating.

use crate::character::Root;
use crate::controller::Characters;
use crate::dataset::Dataset;
use crate::model::MotionModel;
use crate::recording::Recording;
use crate::speed::{self, root_speed, SpeedHistogram};
use crate::web::view::{cell_view_methods, View};
use crate::web::{draw, model_and_clips, new_take, take_bvh, Clips, Model};
use glam::Vec2;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use std::collections::VecDeque;
use std::rc::Rc;
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

/// Steps of trajectory kept (the paper's figure shows 300).
const TRAIL: usize = 300;
/// Steps of gating history (5 s at 30 Hz).
const GATE_HISTORY: usize = 150;
const GATE_COLOURS: [&str; 8] = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"];

/// Characters at the start, and the upper end of the page's slider (app.js sets it from here).
const COUNT: usize = 8;
const MAX_COUNT: usize = 16;
/// The first start frame: a third into the first clip, mid-motion (as [`crate::dataset::Clip::mid_motion`]).
const START_AT: f32 = 1.0 / 3.0;

#[wasm_bindgen]
pub struct RandomWalkCell {
    model: Rc<MotionModel>,
    clips: Rc<Dataset>,
    chars: Characters,
    rng: SmallRng,
    count: usize,
    /// The pose every walk starts from (feature units).
    start: Vec<f32>,
    trails: Vec<VecDeque<Vec2>>,
    mocap: Vec<Vec2>,
    gates: Vec<VecDeque<Vec<f32>>>,
    /// Root speeds of every frame of the clips, and of the walks since their restart.
    mocap_speeds: SpeedHistogram,
    walk_speeds: SpeedHistogram,
    selected: usize,
    view: View,
    steps: u64,
    /// Characters reset because their pose diverged ([`crate::divergence`]).
    resets: u32,
    /// The selected character's last seconds, for BVH download (a new selection starts a new take).
    take: Recording,
}

#[wasm_bindgen]
impl RandomWalkCell {
    #[wasm_bindgen(constructor)]
    pub fn new(model: &Model, clips: &Clips, seed: u32) -> Result<RandomWalkCell, JsError> {
        let (model, clips) = model_and_clips(model, clips)?;
        let chars = Characters::new(&model, &[clips.frame(0)], vec![Root::default()]);
        let mocap_speeds = SpeedHistogram::of((0..clips.num_frames()).map(|i| root_speed(clips.frame(i), clips.fps)));
        let mut c = RandomWalkCell {
            model,
            chars,
            rng: SmallRng::seed_from_u64(seed as u64),
            count: COUNT,
            start: Vec::new(),
            trails: Vec::new(),
            mocap: Vec::new(),
            gates: Vec::new(),
            mocap_speeds,
            walk_speeds: SpeedHistogram::default(),
            selected: 0,
            view: View::default(),
            steps: 0,
            resets: 0,
            take: new_take(&clips),
            clips,
        };
        c.set_start(0, START_AT);
        Ok(c)
    }

    /// Start frame: clip `clip` at fraction `at` of its length; a negative clip picks one at random.
    pub fn set_start(&mut self, clip: i32, at: f32) {
        let clips = &self.clips.clips;
        let c = if clip < 0 { self.rng.random_range(0..clips.len()) } else { (clip as usize).min(clips.len() - 1) };
        let at = if clip < 0 { self.rng.random::<f32>() } else { at.clamp(0.0, 1.0) };
        let c = &clips[c];
        let start = c.start + ((c.len() - 1) as f32 * at) as usize;
        self.start = self.clips.frame(start).to_vec();
        // The mocap's own trajectory from the start frame, as in the paper's figure.
        let mut root = Root::default();
        self.mocap = std::iter::once(root.position)
            .chain((start + 1..c.end.min(start + 1 + TRAIL)).map(|i| {
                root.integrate(self.clips.frame(i));
                root.position
            }))
            .collect();
        self.reset()
    }

    /// Start from `pose` (feature units, e.g. a frame of a dropped BVH file), with no mocap
    /// trajectory to compare with.
    pub fn set_start_pose(&mut self, pose: &[f32]) -> Result<(), JsError> {
        if pose.len() != self.model.frame_size() || !pose.iter().all(|v| v.is_finite()) {
            return Err(JsError::new("a start pose must be a finite pose of the model's size"));
        }
        self.start = pose.to_vec();
        self.mocap = vec![Vec2::ZERO];
        self.reset();
        Ok(())
    }

    pub fn set_count(&mut self, n: usize) {
        self.count = n.clamp(1, MAX_COUNT);
        self.reset()
    }

    pub fn count(&self) -> usize {
        self.count
    }

    pub fn max_count() -> usize {
        MAX_COUNT
    }

    /// Where in the first clip the walk starts at first, as a fraction of its length.
    pub fn first_start_at() -> f32 {
        START_AT
    }

    pub fn reset(&mut self) {
        let pose = self.start.as_slice();
        self.chars = Characters::new(&self.model, &vec![pose; self.count], vec![Root::default(); self.count]);
        self.trails = vec![VecDeque::from([Vec2::ZERO]); self.count];
        self.gates = vec![VecDeque::new(); self.count];
        self.walk_speeds = SpeedHistogram::default();
        self.selected = self.selected.min(self.count - 1);
        self.restart_take();
        self.steps = 0;
    }

    pub fn resets(&self) -> u32 {
        self.resets
    }

    pub fn select(&mut self, i: usize) {
        self.selected = i.min(self.count - 1);
        self.restart_take();
    }

    fn restart_take(&mut self) {
        self.take.clear();
        self.take.push(self.chars.roots[self.selected], self.chars.pose(self.selected));
    }

    /// The selected character's last `seconds` as a BVH file.
    pub fn bvh(&self, seconds: f32) -> Result<String, JsError> {
        take_bvh(&self.take, &self.model, &self.clips, seconds)
    }

    pub fn step(&mut self) {
        self.chars.random_walk_step(&self.model, &mut self.rng);
        let e = self.model.info.config.num_experts;
        for i in 0..self.count {
            if self.chars.restart_if_diverged(&self.model, i, &self.start) {
                self.trails[i] = VecDeque::from([self.chars.roots[i].position]);
                if i == self.selected {
                    self.take.clear();
                }
                self.resets += 1;
            }
            if i == self.selected {
                self.take.push(self.chars.roots[i], self.chars.pose(i));
            }
            let t = &mut self.trails[i];
            t.push_back(self.chars.roots[i].position);
            if t.len() > TRAIL + 1 {
                t.pop_front();
            }
            self.walk_speeds.add(root_speed(self.chars.pose(i), self.clips.fps));
            let g = &mut self.gates[i];
            g.push_back(self.chars.gates[i * e..(i + 1) * e].to_vec());
            if g.len() > GATE_HISTORY {
                g.pop_front();
            }
        }
        self.steps += 1;
    }

    /// 3D view of all characters; the camera follows the selected one.
    pub fn draw(&mut self, ctx: &CanvasRenderingContext2d, width: f32, height: f32) {
        let layout = self.model.info.layout;
        let proj = self.view.begin(ctx, width, height, self.chars.roots[self.selected].position);
        let sk = &self.model.info.skeleton;
        let mocap: Vec<Vec2> = self.mocap.clone();
        draw::ground_path(ctx, &proj, &mocap, "rgba(31,119,180,0.8)", 2.0);
        let joints: Vec<_> = (0..self.count).map(|i| self.chars.roots[i].world_joints(&layout, self.chars.pose(i))).collect();
        for j in &joints {
            draw::shadow(ctx, &proj, j);
        }
        for (i, j) in joints.iter().enumerate() {
            let trail: Vec<Vec2> = self.trails[i].iter().copied().collect();
            draw::ground_path(ctx, &proj, &trail, "rgba(0,0,0,0.25)", 1.0);
            draw::skeleton(ctx, &proj, sk, j, i);
        }
    }

    /// Top-down root trajectories of the last 300 steps; the mocap's own in blue, on top.
    pub fn draw_trajectories(&self, ctx: &CanvasRenderingContext2d, width: f64, height: f64) {
        let trails: Vec<Vec<Vec2>> = self.trails.iter().map(|t| t.iter().copied().collect()).collect();
        let colours: Vec<String> = (0..self.count).map(|i| draw::css(draw::PALETTE[i % draw::PALETTE.len()].1, 1.0)).collect();
        let mut series: Vec<(&[Vec2], &str)> = trails.iter().map(|t| t.as_slice()).zip(colours.iter().map(String::as_str)).collect();
        series.push((&self.mocap, "#1f77b4"));
        draw::top_down(ctx, width, height, &series);
    }

    /// The fraction of the walks' frames since the restart, and of the mocap's, faster than
    /// [`speed::RUNNING_SPEED`].
    pub fn walk_running_fraction(&self) -> f64 {
        self.walk_speeds.running_fraction()
    }

    pub fn mocap_running_fraction(&self) -> f64 {
        self.mocap_speeds.running_fraction()
    }

    /// The walks' root speeds since the restart against the mocap's (percent of frames per bin).
    pub fn draw_speed_mix(&self, ctx: &CanvasRenderingContext2d, width: f64, height: f64) {
        let (walks, mocap) = (self.walk_speeds.fractions(), self.mocap_speeds.fractions());
        let pct = |f: f64| format!("{:.0} %", 100.0 * f);
        let series = [
            (&walks[..], "#d62728", &*format!("random walks: {} running", pct(self.walk_running_fraction()))),
            (&mocap[..], "#1f77b4", &*format!("mocap: {} running", pct(self.mocap_running_fraction()))),
        ];
        draw::histograms(ctx, width, height, &series, speed::BIN, "m/s");
    }

    /// Blending coefficients of the selected character over the last 5 s.
    pub fn draw_gating(&self, ctx: &CanvasRenderingContext2d, width: f64, height: f64) {
        let e = self.model.info.config.num_experts;
        let hist = &self.gates[self.selected];
        let series: Vec<Vec<f32>> = (0..e).map(|k| hist.iter().map(|g| g[k]).collect()).collect();
        draw::time_series(
            ctx,
            width,
            height,
            &series,
            &GATE_COLOURS,
            &(1..=e).map(|k| format!("expert {k}")).collect::<Vec<_>>(),
            &format!("expert weights, character {}, last 5 s", self.selected + 1),
        );
    }
}

cell_view_methods!(RandomWalkCell);
