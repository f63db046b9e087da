//! Shared by the native and wasm tests: fixed inputs for the committed decoder.

use mvae::dataset::Dataset;
use mvae::weights::MotionModel;

pub const MODEL: &[u8] = include_bytes!("../../assets/mvae.safetensors");
pub const CLIPS: &[u8] = include_bytes!("../../assets/clips.safetensors");
/// Decoder outputs computed natively for [`reference_inputs`] (written by tests/decoder_reference.rs).
pub const REFERENCE_PATH: &str = "tests/fixtures/decoder_reference.safetensors";
pub const BATCH: usize = 4;

/// Normalised previous poses (frames of the exported clips) and latents from a fixed formula.
pub fn reference_inputs(model: &MotionModel, clips: &Dataset) -> (Vec<f32>, Vec<f32>) {
    let mut prev: Vec<f32> = (0..BATCH).flat_map(|b| clips.frame(b * 37).to_vec()).collect();
    model.info.norm.normalise(&mut prev);
    let z = (0..BATCH * model.latent_size()).map(|k| (k as f32 * 0.7).sin() * 1.5).collect();
    (prev, z)
}
