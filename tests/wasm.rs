//! Core code running as wasm (under node, by wasm-bindgen-test-runner: scripts/test.sh).
#![cfg(target_arch = "wasm32")]

mod common;

use candle_core::{Device, Tensor};
use common::*;
use glam::{Vec2, Vec3};
use mvae::character::Root;
use mvae::controller::mpc::{control_step, Plan};
use mvae::controller::Characters;
use mvae::dataset::Dataset;
use mvae::model::Condition;
use mvae::model::MotionModel;
use mvae::pose::PoseLayout;
use mvae::task::Target;
use mvae::tensor_file::{TensorFile, TensorFileWriter};
use rand::rngs::SmallRng;
use rand::SeedableRng;
use wasm_bindgen_test::*;

fn load() -> (MotionModel, Dataset) {
    (MotionModel::from_bytes(MODEL).unwrap(), Dataset::from_bytes(CLIPS).unwrap())
}

#[wasm_bindgen_test]
fn decoder_matches_native_on_fixed_weights() {
    let (model, clips) = load();
    let (prev, z) = reference_inputs(&model, &clips);
    let f = model.frame_size();
    let reference = include_bytes!("fixtures/decoder_reference.safetensors");
    let file = TensorFile::from_bytes(reference).unwrap();
    let expected = &file.f32("output").unwrap().data;
    // Both wasm backends: the simd128 kernel and candle.
    let kernel = model.decode_slices(Condition::Rows(&prev), &z, BATCH).0;
    let pt = Tensor::from_vec(prev, (BATCH, f), &Device::Cpu).unwrap();
    let zt = Tensor::from_vec(z, (BATCH, model.latent_size()), &Device::Cpu).unwrap();
    let candle: Vec<f32> = model.decode(&pt, &zt).unwrap().0.flatten_all().unwrap().to_vec1().unwrap();
    for (name, out) in [("kernel", kernel), ("candle", candle)] {
        let worst = max_abs_diff(&out, expected);
        assert!(worst < 1e-4, "wasm {name} differs from native by {worst}");
    }
}

#[wasm_bindgen_test]
fn mpc_shortcuts_match_the_full_decoder() {
    let (model, clips) = load();
    assert_shortcuts_match(&model, &clips);
}

/// The integer kernel's wasm lanes (`i32x4.dot_i16x8_s`) against the f32 decoder.
#[wasm_bindgen_test]
fn int16_decoder_stays_close_to_f32() {
    let (model, clips) = load();
    assert_int16_close(&model, &clips);
}

fn walk(model: &MotionModel, clips: &Dataset, seed: u64) -> Vec<f32> {
    let mut chars = Characters::new(model, &[clips.frame(10), clips.frame(10)], vec![Root::default(); 2]);
    let mut rng = SmallRng::seed_from_u64(seed);
    for _ in 0..30 {
        chars.random_walk_step(model, &mut rng);
    }
    chars.roots.iter().flat_map(|r| [r.position.x, r.position.y, r.heading]).chain(chars.poses.iter().copied()).collect()
}

#[wasm_bindgen_test]
fn random_walk_is_deterministic_for_a_seed() {
    let (model, clips) = load();
    let (a, b, c) = (walk(&model, &clips, 3), walk(&model, &clips, 3), walk(&model, &clips, 4));
    assert_eq!(a, b);
    assert_ne!(a, c);
    // The two characters share a start but not their samples.
    assert_ne!(a[0..3], a[3..6]);
}

/// The closest approach to `task`'s target over 8 s (240 steps) of each character, steered by
/// the MPC (N = 200, H = 4) or walking at random.
fn closest_approaches(model: &MotionModel, start: &[f32], task: &Target, n: usize, mpc: bool, seed: u64) -> Vec<f32> {
    let mut chars = Characters::new(model, &vec![start; n], vec![Root::default(); n]);
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut closest = vec![f32::INFINITY; n];
    for _ in 0..240 {
        if mpc {
            control_step(model, &mut chars, task, Plan::default(), &mut rng).unwrap();
        } else {
            chars.random_walk_step(model, &mut rng);
        }
        for (c, r) in closest.iter_mut().zip(&chars.roots) {
            *c = c.min(task.distance(r));
        }
    }
    closest
}

fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    let n = v.len();
    0.5 * (v[(n - 1) / 2] + v[n / 2])
}

#[wasm_bindgen_test]
fn mpc_gets_closer_to_a_target_than_random_walks() {
    let (model, clips) = load();
    let c = &clips.clips[0];
    let start = clips.frame(c.start + c.len() / 3);
    // Target 6.4 m ahead and to the left: the character has to turn towards it.
    let task = Target { target: Vec2::new(4.0, 5.0), ..Target::default() };
    let d0 = task.distance(&Root::default());
    // The planner is chaotic (one seed came within 0.65 m, another 2.6 m): medians of 3 runs
    // against 8 random walks (median 3.1 m).
    let mpc: Vec<f32> = (5..8).map(|seed| closest_approaches(&model, start, &task, 1, true, seed)[0]).collect();
    let free = closest_approaches(&model, start, &task, 8, false, 1);
    let (m, f) = (median(mpc.clone()), median(free.clone()));
    assert!(m <= d0 - 3.0, "MPC came within {m} m (median of {mpc:?}) of a target {d0} m away");
    assert!(m < f, "MPC median {m} m ({mpc:?}) against random walks' {f} m ({free:?})");
}

#[wasm_bindgen_test]
fn policy_matches_native_on_fixed_weights() {
    let (bytes, obs) = reference_policy();
    let p = mvae::controller::policy::Policy::from_bytes(&bytes).unwrap();
    let file = TensorFile::from_bytes(include_bytes!("fixtures/policy_reference.safetensors")).unwrap();
    let worst = max_abs_diff(&p.act(&obs, POLICY_BATCH).unwrap(), &file.f32("actions").unwrap().data)
        .max(max_abs_diff(&p.value(&obs, POLICY_BATCH).unwrap(), &file.f32("values").unwrap().data));
    assert!(worst < 1e-5, "wasm policy differs from native by {worst}");
}

#[wasm_bindgen_test]
fn bad_weights_are_errors() {
    assert!(MotionModel::from_bytes(&MODEL[..MODEL.len() / 2]).is_err());
    assert!(MotionModel::from_bytes(b"not a model").is_err());
    assert!(MotionModel::from_bytes(CLIPS).is_err(), "a dataset is not a model");
    // Valid files but for one field, as a visitor's or a broken server's might be: a model with no
    // experts, clips with a 3e38 m step. The page's readers are the trainer's: refused, saying where.
    let model = TensorFile::from_bytes(MODEL).unwrap();
    let mut w = TensorFileWriter::copy_of(&model);
    let mut config: serde_json::Value = serde_json::from_str(model.meta("config").unwrap()).unwrap();
    config["num_experts"] = 0.into();
    w.meta("config", config.to_string());
    let e = MotionModel::from_bytes(&w.to_bytes()).err().expect("no experts").to_string();
    assert!(e.contains("num_experts"), "{e}");
    let mut clips = Dataset::from_bytes(CLIPS).unwrap();
    clips.frames[0] = 3e38;
    let e = Dataset::from_bytes(&clips.to_bytes()).expect_err("a 3e38 m step").to_string();
    assert!(e.contains(&format!("clip `{}` frame 0", clips.clips[0].name)), "{e}");
}

#[wasm_bindgen_test]
fn decoded_poses_keep_the_skeletons_bone_lengths() {
    let (model, clips) = load();
    let start = clips.frame(40).to_vec();
    let mut chars = Characters::new(&model, &[&start], vec![Root::default()]);
    let (sk, layout) = (&model.info.skeleton, model.info.layout);
    for step in 0..30 {
        chars.step(&model, &vec![0.0; model.latent_size()]);
        let joints = chars.roots[0].world_joints(&layout, chars.pose(0));
        let bones: Vec<f32> = (1..joints.len())
            .filter(|&j| sk.parents[j] >= 0)
            .map(|j| ((joints[j] - joints[sk.parents[j] as usize]).length() - sk.bone_lengths[j]).abs())
            .collect();
        let mean = bones.iter().sum::<f32>() / bones.len() as f32;
        assert!(mean < 0.02, "step {step}: mean bone length error {mean} m");
    }
    assert!(max_abs_diff(chars.pose(0), &start) > 0.01, "the decoded pose never changed");
}

#[wasm_bindgen_test]
fn integrating_a_pose_places_its_joints_in_the_world() {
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
