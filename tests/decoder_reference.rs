//! Native decoder outputs for fixed inputs, written to a fixture the wasm test compares against.
//! Run with `UPDATE_FIXTURES=1` after retraining the committed model.
#![cfg(not(target_arch = "wasm32"))]

mod common;

/// Decoder outputs computed natively for `reference_inputs`, compared against by tests/wasm.rs.
const REFERENCE_PATH: &str = "tests/fixtures/decoder_reference.safetensors";

use candle_core::{Device, Tensor};
use common::*;
use mvae::dataset::Dataset;
use mvae::model::Condition;
use mvae::model::MotionModel;
use mvae::tensor_file::{TensorFile, TensorFileWriter};

#[test]
fn fixture_matches_the_native_decoder() {
    let model = MotionModel::from_bytes(MODEL).unwrap();
    let clips = Dataset::from_bytes(CLIPS).unwrap();
    let (prev, z) = reference_inputs(&model, &clips);
    let f = model.frame_size();
    let prev = Tensor::from_vec(prev, (BATCH, f), &Device::Cpu).unwrap();
    let z = Tensor::from_vec(z, (BATCH, model.latent_size()), &Device::Cpu).unwrap();
    let out: Vec<f32> = model.decode(&prev, &z).unwrap().0.flatten_all().unwrap().to_vec1().unwrap();
    if std::env::var_os("UPDATE_FIXTURES").is_some() {
        let mut w = TensorFileWriter::default();
        w.f32("output", &[BATCH, f], &out);
        std::fs::write(REFERENCE_PATH, w.to_bytes()).unwrap();
        // Comparing with what was just written would prove nothing.
        eprintln!("UPDATE_FIXTURES: regenerated {REFERENCE_PATH}, not compared");
        return;
    }
    let expected = TensorFile::from_bytes(&std::fs::read(REFERENCE_PATH).unwrap()).unwrap().f32("output").unwrap().data.clone();
    let worst = max_abs_diff(&out, &expected);
    assert!(worst < 1e-5, "the fixture is stale (max diff {worst}); rerun with UPDATE_FIXTURES=1");
}

/// Both f32 layer kinds: the wasm kernel's (here on SSE lanes) and `gemm`'s, the native decoder's.
#[test]
fn fast_decoder_matches_candle() {
    use mvae::model::fast_decoder::{GemmLayer, Layer, PackedLayer};
    fn check<L: Layer>(name: &str) {
        let model = MotionModel::from_bytes(MODEL).unwrap();
        let clips = Dataset::from_bytes(CLIPS).unwrap();
        let fast: mvae::model::FastDecoder<L> = mvae::model::FastDecoder::new(&model.decoder).unwrap();
        let (mut prev, mut z) = reference_inputs(&model, &clips);
        // An odd batch exercises the kernel's edge rows.
        prev.extend_from_within(..model.frame_size());
        z.extend((0..model.latent_size()).map(|k| k as f32 * 0.1 - 1.0));
        let b = BATCH + 1;
        let (out, gates) = fast.forward(Condition::Rows(&prev), &z, b);
        let t = |v: Vec<f32>, c| Tensor::from_vec(v, (b, c), &Device::Cpu).unwrap();
        let (want, want_g) = model.decode(&t(prev, model.frame_size()), &t(z, model.latent_size())).unwrap();
        let want: Vec<f32> = want.flatten_all().unwrap().to_vec1().unwrap();
        let want_g: Vec<f32> = want_g.flatten_all().unwrap().to_vec1().unwrap();
        let worst = max_abs_diff(&out, &want).max(max_abs_diff(&gates, &want_g));
        assert!(worst < 1e-4, "fast decoder ({name}) differs from candle by {worst}");
    }
    check::<PackedLayer>("PackedLayer");
    check::<GemmLayer>("GemmLayer");
}

#[test]
fn mpc_shortcuts_match_the_full_decoder() {
    assert_shortcuts_match(&MotionModel::from_bytes(MODEL).unwrap(), &Dataset::from_bytes(CLIPS).unwrap());
}

#[test]
fn int16_decoder_stays_close_to_f32() {
    assert_int16_close(&MotionModel::from_bytes(MODEL).unwrap(), &Dataset::from_bytes(CLIPS).unwrap());
}
