//! The hierarchical controller of the Maze runner (paper §6.4, after DeepLoco): a high-level
//! policy picks a target in root space every frame and the frozen Target policy, the low-level
//! controller, walks towards it. Both run at 30 Hz; the low level acts with its mean.

use super::policy::Policy;
use super::Characters;
use crate::model::MotionModel;
use crate::task::{Target, Task, FOOT};
use crate::tensor_file::Result;

#[derive(Clone)]
pub struct LowLevel {
    policy: Policy,
}

impl LowLevel {
    /// Numbers in a high-level action: the target's root-space (left, forward).
    pub const ACTION: usize = 2;
    /// A high-level action in ±1 places the target up to this far along each axis (40 ft, the
    /// authors' code; the paper does not say).
    pub const RANGE: f32 = 40.0 * FOOT;

    /// `policy` must be a Target policy for `model`.
    pub fn new(policy: Policy, model: &MotionModel) -> Result<Self> {
        policy.info.check(Target::NAME, Target::FEATURES, model.latent_size(), model)?;
        Ok(Self { policy })
    }

    /// The latent actions (`n × Z`, in ±1) with which the Target policy walks each character
    /// towards the target its high-level action (`n × 2`) picks.
    pub fn actions(&self, chars: &Characters, high: &[f32]) -> candle_core::Result<Vec<f32>> {
        let mut obs = Vec::with_capacity(chars.len() * self.policy.info.config.observation);
        for (i, a) in high.chunks_exact(Self::ACTION).enumerate() {
            obs.extend_from_slice(chars.pose(i));
            obs.extend(a.iter().map(|a| a.clamp(-1.0, 1.0) * Self::RANGE));
        }
        self.policy.act(&obs, chars.len())
    }
}
