//! Joystick cell (paper §6.2): the learned Joystick controller follows a direction and speed the
//! visitor gives with keys, a gamepad or a drag, relative to the camera as in games.

use super::policy_run::{policy_cell_methods, PolicyRun};
use crate::character::Root;
use crate::pose::wrap_angle;
use crate::task::joystick::WALK_SPEED;
use crate::task::{Joystick, FPS};
use crate::web::meter::Rolling;
use crate::web::view::{cell_view_methods, View};
use crate::web::{draw, model_and_clips, Clips, Model, PolicyFile};
use glam::Vec2;
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

/// A stick pushed less than this keeps the last direction (a released gamepad stick rests near 0).
const DEADZONE: f32 = 0.2;
/// Frames the actual-speed readout averages over (0.5 s: about a stride).
const SPEED_FRAMES: usize = 15;
/// Length of the on-screen heading arrows (m).
const ARROW: f32 = 1.2;

/// One character steered by the visitor (keys, gamepad or touch stick) through the Joystick policy.
#[wasm_bindgen]
pub struct JoystickCell {
    run: PolicyRun<Joystick>,
    speed: Rolling,
    view: View,
    steps: u64,
}

#[wasm_bindgen]
impl JoystickCell {
    #[wasm_bindgen(constructor)]
    pub fn new(model: &Model, clips: &Clips, policy: &PolicyFile, seed: u32) -> Result<JoystickCell, JsError> {
        let (model, _) = model_and_clips(model, clips)?;
        let task = Joystick { random_commands: false, ..Joystick::default() };
        let run = PolicyRun::new(model, clips.clone(), policy, task, None, 1, seed as u64)?;
        let mut c = JoystickCell { run, speed: Rolling::new(SPEED_FRAMES), view: View::default(), steps: 0 };
        c.reset();
        Ok(c)
    }

    /// Restart at the origin from a running start pose, asked to keep going the way it faces.
    pub fn reset(&mut self) {
        let root = Root::default();
        self.run.place(&[root]);
        let walk = self.walk_speed();
        let t = &mut self.run.envs.tasks[0];
        t.direction = root.heading;
        t.speed = walk;
        self.speed.clear();
        self.steps = 0;
    }

    /// How far a stick must be pushed to count (the page's gamepad and touch stick use the same).
    pub fn stick_deadzone() -> f32 {
        DEADZONE
    }

    /// The page slider's first speed (m/s): a walk ([`WALK_SPEED`], within the trained range);
    /// `shift` asks for the top of the range, a run.
    pub fn walk_speed(&self) -> f32 {
        let (lo, hi) = self.run.envs.tasks[0].speed_range;
        WALK_SPEED.clamp(lo, hi)
    }

    /// The trained speed range (m/s), for the page's slider.
    pub fn speed_range(&self) -> Vec<f32> {
        let (lo, hi) = self.run.envs.tasks[0].speed_range;
        vec![lo, hi]
    }

    /// The command: `stick` = (right, forward) relative to the camera, any length (under the
    /// dead zone the direction stays), and the desired speed (m/s, clamped to the trained range).
    pub fn set_command(&mut self, right: f32, forward: f32, speed: f32) {
        let t = &mut self.run.envs.tasks[0];
        let stick = Vec2::new(right, forward);
        if stick.length() >= DEADZONE {
            t.direction = self.view.camera.heading_of(stick);
        }
        t.speed = speed.clamp(t.speed_range.0, t.speed_range.1);
    }

    /// The world heading a stick direction means from the current view (for tests and readouts).
    pub fn view_heading(&self, right: f32, forward: f32) -> f32 {
        self.view.camera.heading_of(Vec2::new(right, forward))
    }

    pub fn step(&mut self) -> Result<(), JsError> {
        self.run.step()?;
        let p = self.run.envs.chars.pose(0);
        self.speed.push(Vec2::new(p[0], p[1]).length() * FPS);
        self.steps += 1;
        Ok(())
    }

    /// The character's heading and the desired direction (radians).
    pub fn heading(&self) -> f32 {
        self.run.root(0).heading
    }

    pub fn direction(&self) -> f32 {
        self.run.envs.tasks[0].direction
    }

    /// The desired direction relative to the heading (radians, positive: to the left).
    pub fn heading_offset(&self) -> f32 {
        wrap_angle(self.direction() - self.heading())
    }

    /// The actual speed over the last 0.5 s (m/s), once there is one.
    pub fn speed(&self) -> Option<f32> {
        self.speed.mean()
    }

    /// The desired speed (m/s).
    pub fn desired_speed(&self) -> f32 {
        self.run.envs.tasks[0].speed
    }

    pub fn draw(&mut self, ctx: &CanvasRenderingContext2d, width: f32, height: f32) {
        let root = self.run.root(0);
        let proj = self.view.begin(ctx, width, height, root.position);
        let t = &self.run.envs.tasks[0];
        let speed = self.speed.mean().unwrap_or(0.0);
        // Desired direction (red) and actual facing (blue) from the character's feet.
        for (heading, colour) in [(t.direction, "#d62728"), (root.heading, "#1f77b4")] {
            let tip = root.position + ARROW * Vec2::new(heading.sin(), heading.cos());
            draw::ground_arrow(ctx, &proj, root.position, tip, colour);
        }
        self.run.draw(ctx, &proj, 0);
        // Speed bar: actual speed filled, desired speed as a tick, over the trained range.
        let (lo, hi) = t.speed_range;
        let frac = |v: f32| ((v - 0.0) / (hi * 1.1)).clamp(0.0, 1.0) as f64;
        let (x, y, w, h) = (12.0, height as f64 - 24.0, 180.0, 10.0);
        ctx.set_fill_style_str("rgba(0,0,0,0.08)");
        ctx.fill_rect(x, y, w, h);
        ctx.set_fill_style_str("rgba(31,119,180,0.8)");
        ctx.fill_rect(x, y, w * frac(speed), h);
        ctx.set_fill_style_str("rgba(0,0,0,0.15)");
        ctx.fill_rect(x + w * frac(lo), y + h - 2.0, w * (frac(hi) - frac(lo)), 2.0);
        ctx.set_fill_style_str("#d62728");
        ctx.fill_rect(x + w * frac(t.speed) - 1.0, y - 4.0, 2.0, h + 8.0);
        ctx.set_fill_style_str("#444");
        ctx.set_font("12px sans-serif");
        let _ = ctx.fill_text(&format!("speed {speed:.1} m/s, asked {:.1}", t.speed), x, y - 8.0);
    }
}

cell_view_methods!(JoystickCell);
policy_cell_methods!(JoystickCell);
