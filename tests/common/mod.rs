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
    use mvae::model::{Condition, Precision};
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
        let d = max_abs_diff(&model.decode_root_velocities(Precision::F32, cond, &z, b), &want);
        assert!(d < 1e-5, "root velocities ({cond:?}) differ from the full decoder by {d}");
    }
}

/// Observations per batch of the reference policy.
pub const POLICY_BATCH: usize = 3;

/// A small policy file with weights from a fixed formula, and observations for it.
pub fn reference_policy() -> (Vec<u8>, Vec<f32>) {
    use mvae::controller::policy::{PolicyConfig, PolicyInfo};
    use mvae::tensor_file::TensorFileWriter;
    let cfg = PolicyConfig { observation: 10, action: 4, hidden: vec![16, 16] };
    let info = PolicyInfo { config: cfg.clone(), task: "target".into(), pose: 8, decoder: "0".into() };
    let mut w = TensorFileWriter::default();
    info.write(&mut w);
    let mut k = 0.0f32;
    let mut fill = |n: usize| -> Vec<f32> {
        (0..n)
            .map(|_| {
                k += 1.0;
                (k * 0.618).sin() * 0.4
            })
            .collect()
    };
    for (net, out) in [("actor", cfg.action), ("critic", 1)] {
        for (i, (a, b)) in cfg.layer_sizes(out).into_iter().enumerate() {
            w.f32(&format!("{net}.{i}.weight"), &[a, b], &fill(a * b)).f32(&format!("{net}.{i}.bias"), &[b], &fill(b));
        }
    }
    w.f32("log_std", &[cfg.action], &fill(cfg.action));
    let obs = (0..POLICY_BATCH * cfg.observation).map(|i| (i as f32 * 0.37).cos()).collect();
    (w.to_bytes(), obs)
}

/// The fixture: the reference policy's outputs.
pub fn reference_file(actions: &[f32], values: &[f32]) -> Vec<u8> {
    let mut w = mvae::tensor_file::TensorFileWriter::default();
    w.f32("actions", &[actions.len()], actions).f32("values", &[values.len()], values);
    w.to_bytes()
}

/// The 16-bit integer decoder (the MPC's rollouts) stays close to f32 on real poses, through
/// both conditions and the root-velocity shortcut, and a non-finite input stays non-finite
/// (a diverged rollout must not be ranked).
pub fn assert_int16_close(model: &MotionModel, clips: &Dataset) {
    use mvae::model::{Condition, Precision};
    let (f, zd, b) = (model.frame_size(), model.latent_size(), 7);
    let (prev, _) = reference_inputs(model, clips);
    let rows: Vec<f32> = prev[..BATCH * f].iter().cycle().take(b * f).copied().collect();
    let z: Vec<f32> = (0..b * zd).map(|k| (k as f32 * 1.3).cos() * 1.5).collect();
    for (name, cond) in [("rows", Condition::Rows(&rows)), ("shared", Condition::Shared(&prev[f..2 * f]))] {
        let (want, want_gates) = model.decode_slices_in(Precision::F32, cond, &z, b);
        let (got, gates) = model.decode_slices_in(Precision::Int16, cond, &z, b);
        let (d, g) = (max_abs_diff(&got, &want), max_abs_diff(&gates, &want_gates));
        let mean = got.iter().zip(&want).map(|(x, y)| (x - y).abs()).sum::<f32>() / got.len() as f32;
        // Normalised features (unit variance): 11-bit weights and activations, three layers
        // (measured with the committed decoder: 0.003 at most, 0.0004 on average).
        assert!(
            d < INT16_MAX_ERROR && mean < INT16_MEAN_ERROR && g < INT16_MAX_ERROR,
            "int16 ({name}) differs from f32 by {d} at most, {mean} on average, gates by {g}"
        );
        let v = model.decode_root_velocities(Precision::Int16, cond, &z, b);
        let w = model.decode_root_velocities(Precision::F32, cond, &z, b);
        let scale = w.iter().fold(0f32, |m, x| m.max(x.abs()));
        assert!(max_abs_diff(&v, &w) < INT16_MAX_ERROR * scale, "int16 root velocities differ by {} of {scale}", max_abs_diff(&v, &w));
    }
    let mut bad = rows.clone();
    bad[f + 3] = f32::NAN;
    let (out, _) = model.decode_slices_in(Precision::Int16, Condition::Rows(&bad), &z, b);
    assert!(out[f..2 * f].iter().all(|v| !v.is_finite()), "a NaN input decoded to finite numbers");
    assert!(out[..f].iter().chain(&out[2 * f..]).all(|v| v.is_finite()), "a NaN in one row reached another");
}
const INT16_MAX_ERROR: f32 = 0.01;
const INT16_MEAN_ERROR: f32 = 0.002;
