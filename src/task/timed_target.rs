//! Timed Target (paper §6.1, Figure 6 right): Target with a time budget per target, observed in
//! seconds; when it runs out a new target comes without the bonus. The authors' code lacks it; their
//! shipped critic reads the remaining time in seconds over about 0–10 s, which is the range here.

use super::{energy, Target, Task, FPS};
use crate::character::Root;
use crate::pose::PoseLayout;
use rand::rngs::SmallRng;
use rand::Rng;

#[derive(Clone, Debug, PartialEq)]
pub struct TimedTarget {
    pub target: Target,
    /// Seconds left for the current target.
    pub remaining: f32,
    /// Budgets are drawn uniformly in `[0, max_budget]` seconds.
    pub max_budget: f32,
}

impl Default for TimedTarget {
    fn default() -> Self {
        Self { target: Target::default(), remaining: 0.0, max_budget: 10.0 }
    }
}

impl TimedTarget {
    fn new_budget(&mut self, rng: &mut SmallRng) {
        self.remaining = rng.random_range(0.0..=self.max_budget);
    }
}

impl Task for TimedTarget {
    const NAME: &'static str = "timed-target";
    const FEATURES: usize = 3;

    fn reset(&mut self, root: &Root, rng: &mut SmallRng) {
        self.target.reset(root, rng);
        self.new_budget(rng);
    }

    fn observe(&self, root: &Root, out: &mut [f32]) {
        self.target.observe(root, &mut out[..2]);
        out[2] = self.remaining;
    }

    fn step(&mut self, before: &Root, after: &Root, pose: &[f32], layout: &PoseLayout, rng: &mut SmallRng) -> f32 {
        let reached = self.target.reached_count;
        let r = self.target.progress_and_bonus(before, after, rng) - self.target.energy_weight * energy(pose, layout);
        self.remaining -= 1.0 / FPS;
        if self.target.reached_count > reached {
            self.new_budget(rng);
        } else if self.remaining <= 0.0 {
            // Out of time: a new target, no bonus.
            self.target.respawn(after, rng);
            self.new_budget(rng);
        }
        r
    }

    fn successes(&self) -> usize {
        self.target.reached_count
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    #[test]
    fn a_target_times_out_without_bonus() {
        let (mut t, root) = (TimedTarget::default(), Root::new(Vec2::ZERO, 0.0));
        let (layout, still, mut rng) = crate::task::started(&mut t, &root, 3);
        t.remaining = 0.05; // two frames
        let first = t.target.target;
        let mut obs = [0.0; 3];
        t.observe(&root, &mut obs);
        assert_eq!(obs[2], 0.05);
        assert_eq!(t.step(&root, &root, &still, &layout, &mut rng), 0.0);
        assert_eq!(t.target.target, first, "still time left");
        assert_eq!(t.step(&root, &root, &still, &layout, &mut rng), 0.0, "no bonus on a timeout");
        assert_ne!(t.target.target, first, "timed out: a new target");
        assert!((0.0..=10.0).contains(&t.remaining));
        assert_eq!(t.successes(), 0);
    }
}
