//! Clip playback: the mocap clips exported with the page, replayed by integrating their root
//! velocities exactly as a model's predictions are.

use crate::character::Root;
use crate::dataset::Dataset;
use crate::web::view::{cell_view_methods, View};
use crate::web::{draw, Clips};
use glam::Vec2;
use std::rc::Rc;
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

#[wasm_bindgen]
pub struct ClipPlayer {
    data: Rc<Dataset>,
    clip: usize,
    frame: usize,
    root: Root,
    trail: Vec<Vec2>,
    view: View,
    steps: u64,
}

#[wasm_bindgen]
impl ClipPlayer {
    #[wasm_bindgen(constructor)]
    pub fn new(clips: &Clips) -> ClipPlayer {
        let mut p = ClipPlayer {
            data: clips.data.clone(),
            clip: 0,
            frame: 0,
            root: Root::default(),
            trail: Vec::new(),
            view: View::default(),
            steps: 0,
        };
        p.set_clip(0);
        p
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
        self.steps += 1;
    }

    pub fn draw(&mut self, ctx: &CanvasRenderingContext2d, width: f32, height: f32) {
        let pose = self.data.frame(self.frame);
        let joints = self.root.world_joints(&self.data.layout, pose);
        let proj = self.view.begin(ctx, width, height, self.root.position);
        draw::ground_path(ctx, &proj, &self.trail, "rgba(31,119,180,0.6)", 2.0);
        draw::shadow(ctx, &proj, &joints);
        draw::skeleton(ctx, &proj, &self.data.skeleton, &joints, 0);
    }
}

cell_view_methods!(ClipPlayer);
