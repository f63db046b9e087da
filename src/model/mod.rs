//! The network and its two inference forms.
//!
//! - [`shape`]: the decoder's layers, defined once, from which every form below is built;
//! - [`mvae`]: the Motion VAE in candle (encoder, mixture-of-experts decoder, losses), used for
//!   training and as the reference definition of names, shapes and maths;
//! - [`fast_decoder`]: the same decoder on plain `f32` slices with a SIMD kernel, what the page
//!   and the controllers run;
//! - [`motion_model`]: the weights file and the loaded model that holds both decoders.

pub mod fast_decoder;
pub mod motion_model;
pub mod mvae;
pub mod shape;

pub use fast_decoder::{Condition, FastDecoder, Precision};
pub use motion_model::{ModelInfo, MotionModel};
pub use mvae::{fill_one_hot, losses, with_one_hots, Decoder, Encoder, Mvae, MvaeConfig};
pub use shape::{Activation, DecoderShape, LayerShape, Part};
