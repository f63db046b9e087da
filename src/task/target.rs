//! Target (paper §6.1): walk to a target placed at random in a 120 × 80 ft arena; reached when the
//! root (the pelvis on the ground) is within 2 ft, and a new target comes at once.

use super::{energy, Task, FOOT, FPS};
use crate::character::Root;
use crate::pose::PoseLayout;
use glam::Vec2;
use rand::rngs::SmallRng;
use rand::Rng;

/// The MPC's own scoring adds this for each step ending within reach (its progress in metres).
pub const MPC_BONUS: f32 = 1.0;
/// The MPC's top speed (m/s), the mocap's running pace (root speed p95 2.97 m/s in the locomotion
/// import). Faster rollouts are the decoder extrapolating: on the motion-range decoder the planner
/// picked them, ran at 4–4.7 m/s and came to poses from which every sampled latent diverged (50
/// divergences in 50 evaluation episodes; 38 with this top speed).
pub const MPC_TOP_SPEED: f32 = 3.0;
/// What each step faster than [`MPC_TOP_SPEED`] costs a rollout (m of progress): more than any
/// rollout earns, so the planner takes the best rollout within the top speed and speeds only
/// when every rollout does. (A cost of twice the distance beyond it left 8 of the 10 divergences
/// of 8 characters' episodes.)
pub const MPC_SPEEDING_COST: f32 = 100.0;

/// The task's reward per frame, in feet: progress towards the target, plus `bonus` on the step
/// that reaches it (the target then moves, so it is paid once per target), minus
/// `energy_weight · E`.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    /// Arena half extents in world (x, z), centred on the origin.
    pub half_extent: Vec2,
    pub target: Vec2,
    pub reach_radius: f32,
    pub bonus: f32,
    /// Weight of the energy penalty (the paper: 0.8; 0 trains the policy "without" it, Figure 7).
    pub energy_weight: f32,
    /// A new target lies at most this far from the character (the paper: anywhere in the arena).
    pub respawn_range: f32,
    /// A reached target moves at once (the paper); otherwise it stays where it is (the page's
    /// toggle) and counts again only after the character left it.
    pub respawn_on_reach: bool,
    /// Targets reached this episode.
    pub reached_count: usize,
}

impl Default for Target {
    fn default() -> Self {
        Self {
            half_extent: Vec2::new(60.0, 40.0) * FOOT,
            target: Vec2::new(5.0, 5.0),
            reach_radius: 2.0 * FOOT,
            bonus: 20.0,
            energy_weight: 0.8,
            respawn_range: f32::INFINITY,
            respawn_on_reach: true,
            reached_count: 0,
        }
    }
}

impl Target {
    pub fn distance(&self, root: &Root) -> f32 {
        (self.target - root.position).length()
    }

    pub fn reached(&self, root: &Root) -> bool {
        self.distance(root) <= self.reach_radius
    }

    /// The MPC's score of a step (paper §4.2: progress, metres) plus [`MPC_BONUS`] for every step
    /// of a rollout that ends within reach (rollouts keep the target fixed), less
    /// [`MPC_SPEEDING_COST`] for a step faster than [`MPC_TOP_SPEED`].
    pub fn mpc_score(&self, before: &Root, after: &Root) -> f32 {
        let progress = self.distance(before) - self.distance(after);
        let speeding = (after.position - before.position).length() * FPS > MPC_TOP_SPEED;
        progress + if self.reached(after) { MPC_BONUS } else { 0.0 } - if speeding { MPC_SPEEDING_COST } else { 0.0 }
    }

    /// A new target uniformly in the arena, pulled within `respawn_range` of the character.
    pub fn respawn(&mut self, root: &Root, rng: &mut impl Rng) {
        let h = self.half_extent;
        let p = Vec2::new(rng.random_range(-h.x..h.x), rng.random_range(-h.y..h.y));
        // Both ends lie in the (convex) arena while the character does; the clamp covers one that left it.
        self.target = (root.position + (p - root.position).clamp_length_max(self.respawn_range)).clamp(-h, h);
    }

    /// Keep a clicked target inside the arena.
    pub fn set_target(&mut self, p: Vec2) {
        self.target = p.clamp(-self.half_extent, self.half_extent);
    }

    /// The target in the character's root space (x left, y forward), metres.
    pub fn local_target(&self, root: &Root) -> Vec2 {
        root.world_to_local_2d(self.target - root.position)
    }

    /// Progress and bonus in feet for `before` → `after`, respawning a reached target; the
    /// Target and timed Target rewards without their energy term.
    pub fn progress_and_bonus(&mut self, before: &Root, after: &Root, rng: &mut SmallRng) -> f32 {
        let progress = (self.distance(before) - self.distance(after)) / FOOT;
        if !self.reached(after) || (!self.respawn_on_reach && self.reached(before)) {
            return progress;
        }
        self.reached_count += 1;
        if self.respawn_on_reach {
            self.respawn(after, rng);
        }
        progress + self.bonus
    }
}

impl Task for Target {
    const NAME: &'static str = "target";
    const FEATURES: usize = 2;

    fn reset(&mut self, root: &Root, rng: &mut SmallRng) {
        self.reached_count = 0;
        self.respawn(root, rng);
    }

    fn observe(&self, root: &Root, out: &mut [f32]) {
        out.copy_from_slice(&self.local_target(root).to_array());
    }

    fn step(&mut self, before: &Root, after: &Root, pose: &[f32], layout: &PoseLayout, rng: &mut SmallRng) -> f32 {
        self.progress_and_bonus(before, after, rng) - self.energy_weight * energy(pose, layout)
    }

    fn successes(&self) -> usize {
        self.reached_count
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn mpc_score_is_progress_plus_its_bonus_less_speeding() {
        let t = Target { target: Vec2::new(0.0, 3.0), ..Target::default() };
        // Steps of 0.09 m in a frame: 2.7 m/s, within the top speed.
        let a = Root::new(Vec2::ZERO, 0.0);
        let b = Root::new(Vec2::new(0.0, 0.09), 0.0);
        assert!((t.mpc_score(&a, &b) - 0.09).abs() < 1e-6);
        assert!((t.mpc_score(&b, &a) + 0.09).abs() < 1e-6);
        let near = Root::new(Vec2::new(0.0, 2.45), 0.0);
        let before = Root::new(Vec2::new(0.0, 2.36), 0.0);
        assert!((t.mpc_score(&before, &near) - (0.09 + MPC_BONUS)).abs() < 1e-5);
        // 0.11 m in a frame is 3.3 m/s: it earns its progress and pays the speeding cost.
        let fast = Root::new(Vec2::new(0.0, 0.11), 0.0);
        assert!((t.mpc_score(&a, &fast) - (0.11 - MPC_SPEEDING_COST)).abs() < 1e-4);
    }

    /// The paper's reward on hand-made steps: 1 ft of progress, the bonus once, the energy term.
    #[test]
    fn reward_is_progress_in_feet_bonus_once_and_energy() {
        let layout = PoseLayout::new(1);
        let mut rng = SmallRng::seed_from_u64(1);
        let still = vec![0.0; layout.dim()];
        let mut t = Target { target: Vec2::new(0.0, 10.0 * FOOT), ..Target::default() };
        let a = Root::new(Vec2::ZERO, 0.0);
        let b = Root::new(Vec2::new(0.0, FOOT), 0.0);
        assert!((t.step(&a, &b, &still, &layout, &mut rng) - 1.0).abs() < 1e-5);
        // Moving 1 ft forward with a root velocity of 1 ft/frame costs 0.8 · 1.
        let mut moving = still.clone();
        moving[1] = FOOT;
        assert!((t.step(&a, &b, &moving, &layout, &mut rng) - (1.0 - 0.8)).abs() < 1e-5);
        // Reaching: progress 8.5 ft plus the bonus, then the target is elsewhere.
        let near = Root::new(Vec2::new(0.0, 9.5 * FOOT), 0.0);
        let r = t.step(&b, &near, &still, &layout, &mut rng);
        assert!((r - (8.5 + 20.0)).abs() < 1e-4, "{r}");
        assert_eq!(t.successes(), 1);
        assert!(!t.reached(&near), "the reached target moved");
        let mut obs = [0.0; 2];
        t.observe(&near, &mut obs);
        assert!((Vec2::from(obs).length() - t.distance(&near)).abs() < 1e-5);
    }

    #[test]
    fn a_kept_target_counts_once_per_visit() {
        let layout = PoseLayout::new(1);
        let mut rng = SmallRng::seed_from_u64(1);
        let still = vec![0.0; layout.dim()];
        let mut t = Target { target: Vec2::new(0.0, 1.0), respawn_on_reach: false, ..Target::default() };
        let (away, on) = (Root::new(Vec2::ZERO, 0.0), Root::new(Vec2::new(0.0, 0.95), 0.0));
        let r = t.step(&away, &on, &still, &layout, &mut rng);
        assert!(r > 20.0 && t.target == Vec2::new(0.0, 1.0), "bonus paid, target kept: {r}");
        assert!(t.step(&on, &on, &still, &layout, &mut rng).abs() < 1e-6, "standing on it pays nothing");
        t.step(&on, &away, &still, &layout, &mut rng);
        t.step(&away, &on, &still, &layout, &mut rng);
        assert_eq!(t.successes(), 2);
    }

    #[test]
    fn the_target_is_observed_in_root_space() {
        let t = Target { target: Vec2::new(1.0, 1.0), ..Target::default() };
        let mut obs = [0.0; 2];
        // Facing +x (heading π/2): the target at world (1, 1) from (0, 1) is 1 m straight ahead.
        t.observe(&Root::new(Vec2::new(0.0, 1.0), std::f32::consts::FRAC_PI_2), &mut obs);
        assert!((Vec2::from(obs) - Vec2::new(0.0, 1.0)).length() < 1e-6, "{obs:?}");
        // Facing +z from (0, 0): it is ahead and 1 m to the left (+x is the character's left).
        t.observe(&Root::new(Vec2::ZERO, 0.0), &mut obs);
        assert!((Vec2::from(obs) - Vec2::new(1.0, 1.0)).length() < 1e-6, "{obs:?}");
    }

    #[test]
    fn respawn_stays_in_the_arena_and_in_range() {
        let mut rng = SmallRng::seed_from_u64(7);
        let root = Root::new(Vec2::new(10.0, -5.0), 0.0);
        let mut t = Target::default();
        let mut far = 0;
        for _ in 0..200 {
            t.respawn(&root, &mut rng);
            assert!(t.target.abs().cmple(t.half_extent).all(), "{:?} outside the arena", t.target);
            far += (t.distance(&root) > 8.0) as usize;
        }
        assert!(far > 50, "unbounded respawns should often land far away ({far} of 200)");
        t.respawn_range = 8.0;
        for _ in 0..200 {
            t.respawn(&root, &mut rng);
            assert!(t.distance(&root) <= 8.0 + 1e-4 && t.target.abs().cmple(t.half_extent).all());
        }
    }
}
