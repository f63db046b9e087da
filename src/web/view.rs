//! The 3D view every cell shares: orbit camera, optional follow, ground and clicks on it.

use super::draw;
use crate::render::{Camera, Projected, Projector, LOOK_AT_HEIGHT};
use glam::{Vec2, Vec3};
use web_sys::CanvasRenderingContext2d;

pub struct View {
    pub camera: Camera,
    pub follow: bool,
    size: (f32, f32),
}

impl Default for View {
    fn default() -> Self {
        Self { camera: Camera::default(), follow: true, size: (1.0, 1.0) }
    }
}

impl View {
    /// Clear the canvas, move the camera to `focus` if following, draw the ground; returns the projector.
    pub fn begin(&mut self, ctx: &CanvasRenderingContext2d, width: f32, height: f32, focus: Vec2) -> Projector {
        self.size = (width, height);
        // A non-finite focus (a character that diverged this frame) leaves the camera where it was.
        if self.follow && focus.is_finite() {
            self.camera.target = Vec3::new(focus.x, LOOK_AT_HEIGHT, focus.y);
        }
        let proj = Projector::new(&self.camera, width, height);
        draw::clear(ctx, width as f64, height as f64);
        let c = Vec2::new(self.camera.target.x, self.camera.target.z);
        // Grid lines out to about what the camera sees at its distance, within 6–40 m.
        draw::ground(ctx, &proj, c, (self.camera.distance * 1.5).clamp(6.0, 40.0) as i32);
        proj
    }

    /// Canvas pixel of a world point in the last drawn frame.
    pub fn screen_of(&self, p: Vec3) -> Option<Projected> {
        Projector::new(&self.camera, self.size.0, self.size.1).project(p)
    }

    /// World ground point (x, z) under canvas pixel `(x, y)` of the last drawn frame.
    pub fn ground_at(&self, x: f32, y: f32) -> Option<Vec2> {
        Projector::new(&self.camera, self.size.0, self.size.1).unproject_to_ground(x, y)
    }
}

/// The methods every cell exports for its view and step count, forwarded to its `view` and
/// `steps` fields: `set_follow(on)`, `orbit(dx, dy)`, `zoom(steps)`, `screen_position(x, z)`,
/// `steps()`.
macro_rules! cell_view_methods {
    ($cell:ty) => {
        #[wasm_bindgen::prelude::wasm_bindgen]
        impl $cell {
            /// Keep the camera on the character, or leave it where the user put it.
            pub fn set_follow(&mut self, on: bool) {
                self.view.follow = on;
            }

            pub fn orbit(&mut self, dx: f32, dy: f32) {
                self.view.camera.orbit(dx, dy);
            }

            pub fn zoom(&mut self, steps: f32) {
                self.view.camera.zoom(steps);
            }

            /// Canvas pixel of the ground point (x, z) in the last drawn frame (empty if behind
            /// the camera).
            pub fn screen_position(&self, x: f32, z: f32) -> Vec<f32> {
                self.view.screen_of(glam::Vec3::new(x, 0.0, z)).map_or(Vec::new(), |p| vec![p.x, p.y])
            }

            /// Steps taken since the last reset.
            pub fn steps(&self) -> f64 {
                self.steps as f64
            }
        }
    };
}
pub(crate) use cell_view_methods;
