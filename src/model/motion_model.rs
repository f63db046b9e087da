//! The self-describing MVAE weights file (`assets/mvae.safetensors`, docs/formats.md): network
//! tensors plus the config, pose layout, skeleton and normalisation needed to use them.

use super::fast_decoder::{Condition, F32Layer, FastDecoder, Int16Layer, Precision};
use super::mvae::{with_one_hots, Decoder, MvaeConfig};
use crate::dataset::Normalisation;
use crate::pose::PoseLayout;
use crate::skeleton::Skeleton;
use crate::tensor_file::{fnv1a, FileError, Result, TensorFile, TensorFileWriter};
use candle_core::{DType, Device, Tensor};
use candle_nn::VarBuilder;
use std::collections::HashMap;

pub const FORMAT: &str = "mvae-model/1";
/// Training checkpoints hold the same description and decoder, plus encoder and optimizer state.
pub const CHECKPOINT_FORMAT: &str = "mvae-checkpoint/1";

/// Everything about a trained model except its tensors.
#[derive(Clone, Debug)]
pub struct ModelInfo {
    pub config: MvaeConfig,
    pub layout: PoseLayout,
    pub skeleton: Skeleton,
    pub norm: Normalisation,
}

impl ModelInfo {
    /// Write the description; tensors are added by the caller.
    pub fn write(&self, w: &mut TensorFileWriter, format: &str) {
        w.meta("format", format).meta_json("config", &self.config);
        self.layout.write(w);
        self.skeleton.write(w);
        self.norm.write(w);
    }

    /// Read the description of a file whose format is one of `formats`.
    pub fn read(f: &TensorFile, formats: &[&str]) -> Result<Self> {
        let got = f.meta("format")?;
        if !formats.contains(&got) {
            return Err(FileError::BadMeta { key: "format".into(), msg: format!("`{got}`, expected one of {formats:?}") });
        }
        let config: MvaeConfig = f.meta_json("config")?;
        config.check().map_err(|msg| FileError::BadMeta { key: "config".into(), msg })?;
        let layout = PoseLayout::read(f)?;
        if layout.dim() != config.frame_size {
            return Err(FileError::Invalid(format!("config frame_size {} but layout dim {}", config.frame_size, layout.dim())));
        }
        let skeleton = Skeleton::read(f)?;
        if skeleton.len() != layout.joints {
            return Err(FileError::Invalid(format!("{} joints in skeleton, {} in layout", skeleton.len(), layout.joints)));
        }
        Ok(Self { norm: Normalisation::read(f, layout.dim())?, config, layout, skeleton })
    }
}

/// Candle tensors named `prefix*` from a parsed file, with the prefix removed.
pub fn tensors_with_prefix(f: &TensorFile, prefix: &str, device: &Device) -> Result<HashMap<String, Tensor>> {
    f.f32s
        .iter()
        .filter_map(|(k, a)| k.strip_prefix(prefix).map(|n| (n.to_string(), a)))
        .map(|(n, a)| {
            Tensor::from_slice(&a.data, a.shape.as_slice(), device).map(|t| (n, t)).map_err(|e| FileError::Invalid(e.to_string()))
        })
        .collect()
}

/// A trained decoder ready for inference.
pub struct MotionModel {
    pub info: ModelInfo,
    pub decoder: Decoder,
    kernel: FastDecoder<F32Layer>,
    /// The same decoder in 16-bit integers, built on first use (only planners use it).
    int16: std::sync::OnceLock<FastDecoder<Int16Layer>>,
    /// How the model was trained (the trainer's record, JSON), when the file says.
    pub training: Option<serde_json::Value>,
    /// FNV-1a of the file: what a policy trained on this decoder records (16 hex digits).
    pub file_hash: String,
}

impl MotionModel {
    /// Load a model file or a training checkpoint (its decoder part).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let f = TensorFile::from_bytes(bytes)?;
        let info = ModelInfo::read(&f, &[FORMAT, CHECKPOINT_FORMAT])?;
        let device = Device::Cpu;
        let tensors = tensors_with_prefix(&f, "decoder.", &device)?;
        let vb = VarBuilder::from_tensors(tensors, DType::F32, &device);
        let decoder = Decoder::new(&info.config, vb).map_err(|e| FileError::Invalid(format!("decoder weights: {e}")))?;
        let kernel: FastDecoder<F32Layer> = FastDecoder::new(&decoder).map_err(|e| FileError::Invalid(e.to_string()))?;
        let training = f.meta("training").ok().and_then(|t| serde_json::from_str(t).ok());
        Ok(Self { info, decoder, kernel, int16: Default::default(), training, file_hash: format!("{:016x}", fnv1a(bytes.iter().copied())) })
    }

    /// One line on how the model was trained, from its record (empty when the file has none).
    pub fn training_summary(&self) -> String {
        let Some(t) = &self.training else { return String::new() };
        let c = &t["config"];
        let epochs: Vec<String> = c["epochs"].as_array().map(|a| a.iter().map(|e| e.to_string()).collect()).unwrap_or_default();
        format!(
            "trained {} epochs ({}) of {} rollouts, {:.1} M frame-steps, β = {}, final recon {:.3} / KL {:.3}, data {} clips {} frames, trainer {}",
            t["epochs_done"],
            epochs.join("/"),
            c["rollouts_per_epoch"],
            t["frame_steps"].as_f64().unwrap_or(0.0) / 1e6,
            c["beta"],
            t["final_recon"].as_f64().unwrap_or(f64::NAN),
            t["final_kl"].as_f64().unwrap_or(f64::NAN),
            t["dataset"]["clips"],
            t["dataset"]["frames"],
            t["commit"].as_str().unwrap_or("?"),
        )
    }

    pub fn frame_size(&self) -> usize {
        self.info.config.frame_size
    }

    pub fn latent_size(&self) -> usize {
        self.info.config.latent_size
    }

    /// The width X of the pose representation the decoder reads and predicts: F, plus one per
    /// motion type ([`MvaeConfig::pose_size`]).
    pub fn pose_size(&self) -> usize {
        self.info.config.pose_size()
    }

    /// Pose representations of normalised poses `poses` (`B × F`), each of motion type
    /// `motion_type(row)` (the rows as they are for a model without types).
    pub fn representations(&self, poses: Vec<f32>, motion_type: impl Fn(usize) -> usize) -> Vec<f32> {
        with_one_hots(poses, self.frame_size(), self.info.config.motion_types.len(), motion_type)
    }

    /// One decoder step for a batch: previous pose representations `[B, X]` (normalised poses,
    /// and motion types where the model has them, [`MotionModel::representations`]) and latents
    /// `[B, Z]` → the next ones `[B, X]` and expert blending coefficients `[B, E]`.
    pub fn decode(&self, prev: &Tensor, z: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
        self.decoder.forward(prev, z)
    }

    /// [`MotionModel::decode`] on row-major slices, through [`F32Layer`]s (faster than candle
    /// in wasm and natively, DEVELOPERS.md).
    pub fn decode_slices(&self, cond: Condition, z: &[f32], batch: usize) -> (Vec<f32>, Vec<f32>) {
        self.decode_slices_in(Precision::F32, cond, z, batch)
    }

    /// [`MotionModel::decode_slices`] in the given arithmetic.
    pub fn decode_slices_in(&self, precision: Precision, cond: Condition, z: &[f32], batch: usize) -> (Vec<f32>, Vec<f32>) {
        match precision {
            Precision::F32 => self.kernel.forward(cond, z, batch),
            Precision::Int16 => self.int16_kernel().forward(cond, z, batch),
        }
    }

    fn int16_kernel(&self) -> &FastDecoder<Int16Layer> {
        // The f32 kernel was built from the same decoder, so this cannot fail.
        self.int16.get_or_init(|| FastDecoder::new(&self.decoder).expect("decoder layers"))
    }

    /// Only the root velocities of the next poses, `B × 3` in feature units (not normalised).
    pub fn decode_root_velocities(&self, precision: Precision, cond: Condition, z: &[f32], batch: usize) -> Vec<f32> {
        let mut v = match precision {
            Precision::F32 => self.kernel.root_velocities(cond, z, batch),
            Precision::Int16 => self.int16_kernel().root_velocities(cond, z, batch),
        };
        self.info.norm.denormalise_leading(&mut v, PoseLayout::ROOT_VELOCITY.len());
        v
    }
}
