//! Core code running as wasm (under node via `wasm-pack test --node`).
#![cfg(target_arch = "wasm32")]

use glam::{Vec2, Vec3};
use mvae::character::Root;
use mvae::pose::PoseLayout;
use wasm_bindgen_test::*;

#[wasm_bindgen_test]
fn decodes_a_pose_into_world_joint_positions() {
    let layout = PoseLayout::new(2);
    let mut pose = vec![0.0f32; layout.dim()];
    // Root moves 0.1 m forward and turns 0.5 rad; joint 1 sits 0.2 m to the root's left, 1 m up.
    pose[1] = 0.1;
    pose[2] = 0.5;
    pose[layout.positions().start + 3..layout.positions().start + 6].copy_from_slice(&[0.2, 1.0, 0.0]);
    let mut root = Root::new(Vec2::ZERO, 0.0);
    root.integrate(&pose);
    let joints = root.world_joints(&layout, &pose);
    assert!((root.position - Vec2::new(0.0, 0.1)).length() < 1e-6);
    // Facing (sin 0.5, cos 0.5); left of it is (cos 0.5, -sin 0.5) in world (x, z).
    let expect = Vec3::new(0.2 * 0.5f32.cos(), 1.0, 0.1 - 0.2 * 0.5f32.sin());
    assert!((joints[1] - expect).length() < 1e-6, "{:?}", joints[1]);
}
