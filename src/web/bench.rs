//! Work loops for the benchmark (`scripts/bench.sh`), timed by the caller in JavaScript.

use super::{js_err, Model};
use crate::model::Precision;
use candle_core::{Device, Tensor};
use wasm_bindgen::prelude::*;

/// Run `iters` decoder calls on a batch of `batch` poses (zeros in normalised space, z = 0.5).
#[wasm_bindgen]
pub fn run_decoder(model: &Model, batch: usize, iters: usize) -> Result<(), JsError> {
    let m = &model.0;
    let prev = Tensor::zeros((batch, m.pose_size()), candle_core::DType::F32, &Device::Cpu).map_err(js_err)?;
    let z = (Tensor::ones((batch, m.latent_size()), candle_core::DType::F32, &Device::Cpu).map_err(js_err)? * 0.5).map_err(js_err)?;
    for _ in 0..iters {
        m.decode(&prev, &z).map_err(js_err)?;
    }
    Ok(())
}

/// As [`run_decoder`], through the hand-written kernel the model decodes with, in f32 or (the
/// MPC's rollouts) 16-bit integers.
#[wasm_bindgen]
pub fn run_kernel_decoder(model: &Model, batch: usize, iters: usize, int16: bool) {
    let m = &model.0;
    let prev = vec![0.0; batch * m.pose_size()];
    let z = vec![0.5; batch * m.latent_size()];
    let precision = if int16 { Precision::Int16 } else { Precision::F32 };
    for _ in 0..iters {
        m.decode_slices_in(precision, crate::model::Condition::Rows(&prev), &z, batch);
    }
}
