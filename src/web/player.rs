//! Clip playback: the mocap clips exported with the page, replayed by integrating their root
//! velocities exactly as a model's predictions are.

use super::{draw, js_err};
use crate::character::Root;
use crate::dataset::Dataset;
use crate::render::{Camera, Projector};
use glam::Vec2;
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

#[wasm_bindgen]
pub struct ClipPlayer {
    data: Dataset,
    clip: usize,
    frame: usize,
    root: Root,
    trail: Vec<Vec2>,
    camera: Camera,
    follow: bool,
    frames_played: u64,
}

#[wasm_bindgen]
impl ClipPlayer {
    /// Parse an exported clips file (the dataset format).
    #[wasm_bindgen(constructor)]
    pub fn new(bytes: &[u8]) -> Result<ClipPlayer, JsError> {
        let data = Dataset::from_bytes(bytes).map_err(js_err)?;
        if data.clips.is_empty() {
            return Err(JsError::new("the clips file holds no clips"));
        }
        let mut p = ClipPlayer { data, clip: 0, frame: 0, root: Root::default(), trail: Vec::new(), camera: Camera::default(), follow: true, frames_played: 0 };
        p.set_clip(0);
        Ok(p)
    }

    pub fn clip_names(&self) -> Vec<String> {
        self.data.clips.iter().map(|c| c.name.clone()).collect()
    }

    pub fn set_clip(&mut self, i: usize) {
        self.clip = i.min(self.data.clips.len() - 1);
        self.frame = self.data.clips[self.clip].start;
        self.root = Root::default();
        self.trail.clear();
    }

    /// Advance one 30 Hz frame; loops at the clip end.
    pub fn step(&mut self) {
        let c = &self.data.clips[self.clip];
        self.frame += 1;
        if self.frame >= c.end {
            self.set_clip(self.clip);
        }
        self.root.integrate(self.data.frame(self.frame));
        self.trail.push(self.root.position);
        self.frames_played += 1;
    }

    pub fn frames_played(&self) -> f64 {
        self.frames_played as f64
    }

    pub fn set_follow(&mut self, on: bool) {
        self.follow = on;
    }

    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.camera.orbit(dx, dy);
    }

    pub fn zoom(&mut self, steps: f32) {
        self.camera.zoom(steps);
    }

    pub fn draw(&mut self, ctx: &CanvasRenderingContext2d, width: f32, height: f32) {
        let pose = self.data.frame(self.frame);
        let joints = self.root.world_joints(&self.data.layout, pose);
        if self.follow {
            self.camera.target = glam::Vec3::new(self.root.position.x, 0.9, self.root.position.y);
        }
        let proj = Projector::new(&self.camera, width, height);
        draw::clear(ctx, width as f64, height as f64);
        draw::ground(ctx, &proj, self.root.position, 8);
        draw::ground_path(ctx, &proj, &self.trail, "rgba(31,119,180,0.6)", 2.0);
        draw::shadow(ctx, &proj, &joints);
        draw::skeleton(ctx, &proj, &self.data.skeleton, &joints, 0);
    }
}
