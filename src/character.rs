//! The character in the world: integrates the root velocities of each predicted pose
//! (paper, Section 5: "the environment uses p_t ... to integrate the root positions").

use crate::pose::{wrap_angle, PoseLayout};
use glam::{Quat, Vec2, Vec3};

/// Global root state: position on the ground (world x, z) and heading (radians).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Root {
    pub position: Vec2,
    pub heading: f32,
}

impl Root {
    pub fn new(position: Vec2, heading: f32) -> Self {
        Self { position, heading }
    }

    /// Advance by one pose: its root displacement is measured in the current (previous-frame) root space.
    pub fn integrate(&mut self, pose: &[f32]) {
        let d = Vec2::new(pose[0], pose[1]);
        self.position += self.local_to_world_2d(d);
        self.heading = wrap_angle(self.heading + pose[2]);
    }

    /// Rotate a root-space ground vector (x = left, y = forward) into world (x, z).
    pub fn local_to_world_2d(&self, v: Vec2) -> Vec2 {
        let (s, c) = self.heading.sin_cos();
        Vec2::new(c * v.x + s * v.y, -s * v.x + c * v.y)
    }

    /// The inverse of [`Root::local_to_world_2d`].
    pub fn world_to_local_2d(&self, v: Vec2) -> Vec2 {
        let (s, c) = self.heading.sin_cos();
        Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
    }

    /// World positions of all joints of `pose` for this root.
    pub fn world_joints(&self, layout: &PoseLayout, pose: &[f32]) -> Vec<Vec3> {
        let rot = Quat::from_rotation_y(self.heading);
        let origin = Vec3::new(self.position.x, 0.0, self.position.y);
        (0..layout.joints).map(|j| origin + rot * layout.position(pose, j)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_forward_is_the_facing_direction() {
        let r = Root::new(Vec2::new(1.0, -2.0), 0.7);
        // Forward in root space (0, 1) is the facing direction (sin h, cos h) in world (x, z); left
        // (1, 0) is 90° counter-clockwise of it.
        let facing = Vec2::new(0.7f32.sin(), 0.7f32.cos());
        assert!((r.local_to_world_2d(Vec2::new(0.0, 1.0)) - facing).length() < 1e-6);
        let left = r.local_to_world_2d(Vec2::new(1.0, 0.0));
        assert!(left.dot(facing).abs() < 1e-6 && (left - Vec2::new(0.7f32.cos(), -(0.7f32.sin()))).length() < 1e-6);
    }

    #[test]
    fn integrate_walks_forward_and_turns() {
        let layout = PoseLayout::new(1);
        let mut pose = vec![0.0; layout.dim()];
        pose[1] = 0.1; // forward 10 cm
        let mut r = Root::new(Vec2::ZERO, std::f32::consts::FRAC_PI_2); // facing +x
        r.integrate(&pose);
        assert!((r.position - Vec2::new(0.1, 0.0)).length() < 1e-6);
        pose[2] = 0.5;
        r.integrate(&pose);
        assert!((r.heading - (std::f32::consts::FRAC_PI_2 + 0.5)).abs() < 1e-6);
    }
}
