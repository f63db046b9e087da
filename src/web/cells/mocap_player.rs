//! Clip playback: the mocap clips exported with the page, or a BVH file the visitor drops,
//! replayed by integrating their root velocities exactly as a model's predictions are; beside
//! it, the model's random walk from the clip's first frame.

use crate::bvh::Bvh;
use crate::character::Root;
use crate::controller::Characters;
use crate::dataset::Dataset;
use crate::model::MotionModel;
use crate::pose::features;
use crate::web::view::{cell_view_methods, View};
use crate::web::{draw, js_err, model_and_clips, new_take, take_bvh, Clips, Model};
use glam::Vec2;
use rand::rngs::SmallRng;
use rand::SeedableRng;
use std::rc::Rc;
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

/// Where the model's character walks beside the clip: this far to the clip's left (m).
const BESIDE: f32 = 1.5;
/// The longest file a visitor may drop: 10 minutes at the data's rate, parsed on the page's thread.
const MAX_DROPPED_FRAMES: usize = 18_000;

#[wasm_bindgen]
pub struct ClipPlayer {
    model: Rc<MotionModel>,
    data: Rc<Dataset>,
    /// The clip playing: its name and poses (feature units).
    name: String,
    frames: Vec<Vec<f32>>,
    frame: usize,
    root: Root,
    trail: Vec<Vec2>,
    /// The model's character, started from the clip's first frame at each loop; `None` when off.
    beside: Option<Characters>,
    rng: SmallRng,
    view: View,
    steps: u64,
}

#[wasm_bindgen]
impl ClipPlayer {
    #[wasm_bindgen(constructor)]
    pub fn new(model: &Model, clips: &Clips, seed: u32) -> Result<ClipPlayer, JsError> {
        let (model, data) = model_and_clips(model, clips)?;
        let mut p = ClipPlayer {
            model,
            data,
            name: String::new(),
            frames: Vec::new(),
            frame: 0,
            root: Root::default(),
            trail: Vec::new(),
            beside: None,
            rng: SmallRng::seed_from_u64(seed as u64),
            view: View::default(),
            steps: 0,
        };
        p.set_clip(0);
        p.set_beside(true);
        Ok(p)
    }

    /// Play clip `i` of the shipped clips.
    pub fn set_clip(&mut self, i: usize) {
        let c = &self.data.clips[i.min(self.data.clips.len() - 1)];
        self.name = c.name.clone();
        self.frames = (c.start..c.end).map(|f| self.data.frame(f).to_vec()).collect();
        self.restart();
    }

    /// Play a BVH file (its text; `file` names it in errors): read by the trainer's reader, its
    /// joints found by name in the model's skeleton. Says what was loaded; an unreadable file is
    /// an error naming the file and line, and the clip playing stays.
    pub fn load_bvh(&mut self, text: &str, file: &str) -> Result<String, JsError> {
        let data = self.data.clone();
        let rig = data.skeleton.rig.as_ref().ok_or_else(|| JsError::new("the clips file has no BVH rig to match a file with"))?;
        let bvh = Bvh::parse(text, file).map_err(js_err)?;
        let seconds = bvh.num_frames() as f32 * bvh.frame_time;
        if bvh.num_frames() > MAX_DROPPED_FRAMES * 4 || seconds > MAX_DROPPED_FRAMES as f32 / data.fps {
            return Err(js_err(format!("{file}: {} frames ({seconds:.0} s) is more than this page plays (10 minutes)", bvh.num_frames())));
        }
        let world = rig.pose_frames(&bvh, data.fps).map_err(|e| js_err(format!("{file}: {e}")))?;
        let poses = features(&world[..world.len().min(MAX_DROPPED_FRAMES + 1)], &rig.axes());
        if poses.len() < 2 {
            return Err(js_err(format!("{file}: too short to play (it needs at least three frames)")));
        }
        if let Some((t, _)) = poses.iter().enumerate().find(|(_, p)| !p.iter().all(|v| v.is_finite() && v.abs() < 1e3)) {
            return Err(js_err(format!("{file}: frame {} gives values the model cannot take", t + 2)));
        }
        self.name = file.to_string();
        self.frames = poses;
        self.restart();
        Ok(format!(
            "{file}: {} frames ({:.1} s) on the model's {} joints",
            self.frames.len(),
            self.frames.len() as f32 / data.fps,
            rig.pose_joints()
        ))
    }

    /// The clip playing (its last `seconds`) as a BVH file: the shipped data's motion in its own
    /// skeleton.
    pub fn bvh(&self, seconds: f32) -> Result<String, JsError> {
        let mut take = new_take(&self.data);
        let mut root = Root::default();
        for (t, pose) in self.frames.iter().enumerate() {
            if t > 0 {
                root.integrate(pose);
            }
            take.push(root, pose);
        }
        take_bvh(&take, &self.model, &self.data, seconds)
    }

    /// The clip playing's name.
    pub fn clip_name(&self) -> String {
        self.name.clone()
    }

    /// The frame shown (feature units), to start the random walk from.
    pub fn pose(&self) -> Vec<f32> {
        self.frames[self.frame].clone()
    }

    /// The model's character beside the clip, on or off.
    pub fn set_beside(&mut self, on: bool) {
        self.beside = on.then(|| self.model_beside());
    }

    fn model_beside(&self) -> Characters {
        let left = self.root.local_to_world_2d(Vec2::new(BESIDE, 0.0));
        Characters::new(&self.model, &[&self.frames[self.frame]], vec![Root::new(self.root.position + left, self.root.heading)])
    }

    fn restart(&mut self) {
        self.frame = 0;
        self.root = Root::default();
        self.trail.clear();
        if self.beside.is_some() {
            self.beside = Some(self.model_beside());
        }
    }

    /// Advance one 30 Hz frame; loops at the clip end.
    pub fn step(&mut self) {
        self.frame += 1;
        if self.frame >= self.frames.len() {
            self.restart();
        }
        self.root.integrate(&self.frames[self.frame]);
        self.trail.push(self.root.position);
        if let Some(c) = &mut self.beside {
            c.random_walk_step(&self.model, &mut self.rng);
            if c.restart_if_diverged(&self.model, 0, &self.frames[self.frame]) {
                self.beside = Some(self.model_beside());
            }
        }
        self.steps += 1;
    }

    pub fn draw(&mut self, ctx: &CanvasRenderingContext2d, width: f32, height: f32) {
        let layout = self.data.layout;
        let joints = self.root.world_joints(&layout, &self.frames[self.frame]);
        let model = self.beside.as_ref().map(|c| c.roots[0].world_joints(&layout, c.pose(0)));
        let proj = self.view.begin(ctx, width, height, self.root.position);
        draw::ground_path(ctx, &proj, &self.trail, "rgba(31,119,180,0.6)", 2.0);
        draw::shadow(ctx, &proj, &joints);
        draw::skeleton(ctx, &proj, &self.data.skeleton, &joints, 0);
        if let Some(m) = model {
            draw::shadow(ctx, &proj, &m);
            draw::skeleton(ctx, &proj, &self.data.skeleton, &m, 1);
        }
    }
}

cell_view_methods!(ClipPlayer);
