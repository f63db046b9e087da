//! The native half: BVH import, MVAE training and evaluation, PPO for the task policies. Shared math lives in the `mvae` crate.

/// One value from parts computed apart (per thread, per clip): the `Vec` fields concatenated in
/// order, the counters summed. `join_parts!(parts => T { concat: [a, b], sum: [n] })`.
macro_rules! join_parts {
    ($parts:expr => $ty:ty { concat: [$($v:ident),* $(,)?], sum: [$($n:ident),* $(,)?] $(,)? }) => {{
        let mut out = <$ty>::default();
        for p in $parts {
            $(out.$v.extend(p.$v);)*
            $(out.$n += p.$n;)*
        }
        out
    }};
}

pub mod adam;
pub mod backprop;
pub mod bench;
pub mod eval;
pub mod eval_actions;
pub mod eval_policy;
pub mod export;
pub mod flags;
pub mod generate;
pub mod import;
pub mod io;
pub mod mlp;
pub mod plot;
pub mod ppo;
pub mod train;
pub mod train_policy;
pub mod transition;
