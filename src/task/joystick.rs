//! Joystick (paper §6.2): follow a desired direction and speed that change at random; the
//! direction every 4 s, the speed every 8 s.
//!
//! Directions are uniform in [0, 2π) as in the paper (the authors' training code has a bug there:
//! its y component uses the sine of the speed). Speeds are uniform over the mocap's own range
//! (its 5th to 95th percentile root speed, 0.8–3.0 m/s; the data has no standing still), where
//! the paper's data went to 24 ft/s.
//!
//! The reward's speed error is weighted by [`Joystick::speed_weight`] per m/s. The authors' code
//! takes it in feet per frame ([`FT_PER_FRAME`], 0.109 per m/s): with this data's speeds that
//! term is nearly flat (walking at 0.8 instead of 1.6 m/s costs e^−0.09) and the policy walks at
//! about 1 m/s whatever it is asked; in feet per second (the unit the paper gives the speeds in,
//! 3.28 per m/s) or in metres per second (1), both trained and measured, the policy follows the
//! speed but met about half of the new directions or fewer (docs/policies.md).

use super::{Task, FOOT};
use crate::character::Root;
use crate::pose::{wrap_angle, PoseLayout};
use glam::Vec2;
use rand::rngs::SmallRng;
use rand::Rng;

/// The authors' speed error, in feet per frame, as a weight per m/s: 1 / (30 × 0.3048).
pub const FT_PER_FRAME: f32 = 1.0 / (super::FPS * FOOT);

/// A walking pace (m/s; the data's walks go at 1.0–1.2): the page's first asked speed, and what
/// `trainer eval-actions` asks of a Joystick after an action.
pub const WALK_SPEED: f32 = 1.2;

/// Frames between new directions and between new speeds.
pub const DIRECTION_FRAMES: usize = 120;
pub const SPEED_FRAMES: usize = 240;

#[derive(Clone, Debug, PartialEq)]
pub struct Joystick {
    /// Desired world direction, as a heading (facing `(sin, cos)` in world x, z).
    pub direction: f32,
    /// Desired planar root speed, m/s.
    pub speed: f32,
    /// Range speeds are drawn from, m/s.
    pub speed_range: (f32, f32),
    /// The reward's cost of a speed error, per m/s (in the exponent, beside `cos Δθ − 1`).
    pub speed_weight: f32,
    /// New commands at random on fixed frames (training); off, they stay as set (the page's
    /// keys and gamepad).
    pub random_commands: bool,
    /// Frames since the episode started (commands change on fixed frames).
    pub frame: usize,
    /// Frames whose facing was within 5° of the command, for readouts.
    pub on_heading: usize,
}

impl Default for Joystick {
    fn default() -> Self {
        Self {
            direction: 0.0,
            speed: 1.5,
            speed_range: (0.8, 3.0),
            speed_weight: FT_PER_FRAME,
            random_commands: true,
            frame: 0,
            on_heading: 0,
        }
    }
}

impl Joystick {
    /// The command relative to the facing: its angle (positive to the left) and speed.
    pub fn relative_angle(&self, root: &Root) -> f32 {
        wrap_angle(self.direction - root.heading)
    }

    fn new_direction(&mut self, rng: &mut SmallRng) {
        self.direction = wrap_angle(rng.random_range(0.0..std::f32::consts::TAU));
    }

    fn new_speed(&mut self, rng: &mut SmallRng) {
        self.speed = rng.random_range(self.speed_range.0..=self.speed_range.1);
    }
}

impl Task for Joystick {
    const NAME: &'static str = "joystick";
    const FEATURES: usize = 2;

    fn reset(&mut self, _root: &Root, rng: &mut SmallRng) {
        self.frame = 0;
        self.on_heading = 0;
        if self.random_commands {
            self.new_direction(rng);
            self.new_speed(rng);
        }
    }

    /// The desired velocity in root space (x left, y forward), m/s.
    fn observe(&self, root: &Root, out: &mut [f32]) {
        let (s, c) = self.relative_angle(root).sin_cos();
        out.copy_from_slice(&[self.speed * s, self.speed * c]);
    }

    /// exp(cos Δθ − 1 − w |v* − v|), speeds in m/s and `w` the [`Joystick::speed_weight`] (v: the
    /// planar root displacement of the frame, sideways included); then the commands move on.
    fn step(&mut self, _before: &Root, after: &Root, pose: &[f32], _layout: &PoseLayout, rng: &mut SmallRng) -> f32 {
        let rel = self.relative_angle(after);
        let v = Vec2::new(pose[0], pose[1]).length() * super::FPS;
        let r = (rel.cos() - 1.0 - self.speed_weight * (self.speed - v).abs()).exp();
        self.on_heading += usize::from(rel.abs() < 5f32.to_radians());
        self.frame += 1;
        if !self.random_commands {
            return r;
        }
        if self.frame.is_multiple_of(DIRECTION_FRAMES) {
            self.new_direction(rng);
        }
        if self.frame.is_multiple_of(SPEED_FRAMES) {
            self.new_speed(rng);
        }
        r
    }

    fn successes(&self) -> usize {
        self.on_heading
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn reward_and_observation_by_hand() {
        let layout = PoseLayout::new(1);
        let mut rng = SmallRng::seed_from_u64(1);
        let mut j = Joystick { direction: std::f32::consts::FRAC_PI_2, speed: 0.5 * FOOT * 30.0, ..Joystick::default() };
        let root = Root::new(Vec2::ZERO, 0.0);
        // Desired: due +x, the character's left, at 0.5 ft/frame.
        let mut obs = [0.0; 2];
        j.observe(&root, &mut obs);
        assert!((Vec2::from(obs) - Vec2::new(j.speed, 0.0)).length() < 1e-5, "{obs:?}");
        // Moving forward at 0.5 ft/frame, 90° off: exp(0 − 1 − 0).
        let mut pose = vec![0.0; layout.dim()];
        pose[1] = 0.5 * FOOT;
        assert!((j.step(&root, &root, &pose, &layout, &mut rng) - (-1.0f32).exp()).abs() < 1e-5);
        // Facing the command at the wrong speed (0.2 ft/frame): exp(−0.3).
        let facing = Root::new(Vec2::ZERO, std::f32::consts::FRAC_PI_2);
        pose[1] = 0.2 * FOOT;
        assert!((j.step(&facing, &facing, &pose, &layout, &mut rng) - (-0.3f32).exp()).abs() < 1e-5);
        assert_eq!(j.successes(), 1);
        // Weighted per m/s: 1 m/s too slow at weight 0.5 costs e^−0.5.
        let mut ms = Joystick { direction: 0.0, speed: 2.0, speed_weight: 0.5, ..Joystick::default() };
        pose[1] = 1.0 / 30.0;
        assert!((ms.step(&root, &root, &pose, &layout, &mut rng) - (-0.5f32).exp()).abs() < 1e-5);
    }

    #[test]
    fn commands_change_on_their_frames() {
        let (mut j, root) = (Joystick::default(), Root::default());
        let (layout, pose, mut rng) = crate::task::started(&mut j, &root, 2);
        let (mut directions, mut speeds) = (vec![j.direction], vec![j.speed]);
        for _ in 0..SPEED_FRAMES * 2 {
            j.step(&root, &root, &pose, &layout, &mut rng);
            if *directions.last().unwrap() != j.direction {
                directions.push(j.direction);
            }
            if *speeds.last().unwrap() != j.speed {
                speeds.push(j.speed);
            }
        }
        assert_eq!((directions.len(), speeds.len()), (5, 3));
        assert!(speeds.iter().all(|s| (0.8..=3.0).contains(s)));
        j.random_commands = false;
        let held = (j.direction, j.speed);
        for _ in 0..SPEED_FRAMES * 2 {
            j.step(&root, &root, &pose, &layout, &mut rng);
        }
        assert_eq!((j.direction, j.speed), held, "held commands stay as set");
    }
}
