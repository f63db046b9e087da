//! The native half: BVH import, MVAE training and evaluation. Shared math lives in the `mvae` crate.

pub mod adam;
pub mod backprop;
pub mod bench;
pub mod bvh;
pub mod eval;
pub mod export;
pub mod import;
pub mod io;
pub mod plot;
pub mod train;
