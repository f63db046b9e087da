//! The native half: BVH import, MVAE training and evaluation, PPO for the task policies. Shared math lives in the `mvae` crate.

pub mod adam;
pub mod backprop;
pub mod bench;
pub mod bvh;
pub mod eval;
pub mod eval_policy;
pub mod export;
pub mod import;
pub mod io;
pub mod mlp;
pub mod plot;
pub mod ppo;
pub mod train;
pub mod train_policy;
pub mod transition;
