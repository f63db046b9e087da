//! Motion VAEs (Ling et al., SIGGRAPH 2020): the shared core.
//!
//! The modules follow the paper's pipeline: a [`pose`] is the per-frame feature vector, the
//! [`skeleton`] says how its joints connect, the [`model`] (MVAE) predicts the next pose from the
//! previous one and a latent sample, and the [`character`] integrates the predicted root velocities
//! into a world trajectory. [`dataset`] is the file format the trainer writes and the page reads.
//! Everything here builds for native (the trainer) and wasm32 (the playground page).

pub mod action;
pub mod bvh;
pub mod character;
pub mod controller;
pub mod dataset;
pub mod divergence;
pub mod env;
pub mod foot_skate;
#[cfg(not(target_arch = "wasm32"))]
pub mod matmul;
pub mod model;
pub mod pose;
pub mod recording;
pub mod render;
pub mod skeleton;
pub mod speed;
pub mod task;
pub mod tensor_file;

#[cfg(target_arch = "wasm32")]
pub mod web;
