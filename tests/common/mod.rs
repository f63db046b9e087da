//! Shared by the native and wasm tests: fixed inputs for the committed decoder.
#![allow(dead_code)] // each test binary uses a part of it

use mvae::dataset::Dataset;
use mvae::model::MotionModel;

pub const MODEL: &[u8] = include_bytes!("../../assets/mvae.safetensors");
pub const CLIPS: &[u8] = include_bytes!("../../assets/clips.safetensors");
pub const BATCH: usize = 4;

/// Normalised previous poses (frames of the exported clips) and latents from a fixed formula.
pub fn reference_inputs(model: &MotionModel, clips: &Dataset) -> (Vec<f32>, Vec<f32>) {
    let mut prev: Vec<f32> = (0..BATCH).flat_map(|b| clips.frame(b * 37).to_vec()).collect();
    model.info.norm.normalise(&mut prev);
    let z = (0..BATCH * model.latent_size()).map(|k| (k as f32 * 0.7).sin() * 1.5).collect();
    (prev, z)
}

/// Largest absolute difference of two outputs that must have the same, non-zero length.
pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "outputs of different lengths");
    assert!(!a.is_empty(), "empty output");
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0f32, f32::max)
}

/// The decoder's two MPC shortcuts give the full path's numbers: a shared previous pose equals
/// that pose repeated per row, and the root-velocity-only output equals the full output's first
/// columns (denormalised). An odd batch of 7 exercises the kernel's partial row block.
pub fn assert_shortcuts_match(model: &MotionModel, clips: &Dataset) {
    use mvae::model::Condition;
    use mvae::pose::PoseLayout;
    let (f, zd, b) = (model.frame_size(), model.latent_size(), 7);
    let (prev, _) = reference_inputs(model, clips);
    let one = &prev[f..2 * f];
    let rows: Vec<f32> = one.repeat(b);
    let z: Vec<f32> = (0..b * zd).map(|k| (k as f32 * 1.3).cos()).collect();
    let (full, gates) = model.decode_slices(Condition::Rows(&rows), &z, b);
    let (shared, shared_gates) = model.decode_slices(Condition::Shared(one), &z, b);
    let d = max_abs_diff(&full, &shared).max(max_abs_diff(&gates, &shared_gates));
    assert!(d < 1e-5, "shared condition differs from repeated rows by {d}");
    let mut want: Vec<f32> = full.chunks_exact(f).flat_map(|p| &p[PoseLayout::ROOT_VELOCITY]).copied().collect();
    model.info.norm.denormalise_leading(&mut want, PoseLayout::ROOT_VELOCITY.len());
    for cond in [Condition::Rows(&rows), Condition::Shared(one)] {
        let d = max_abs_diff(&model.decode_root_velocities(cond, &z, b), &want);
        assert!(d < 1e-5, "root velocities ({cond:?}) differ from the full decoder by {d}");
    }
}
