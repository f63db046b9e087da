//! Tasks (paper, Section 6): what the character is asked to do and its reward.

use crate::character::Root;
use glam::Vec2;
use rand::Rng;

pub const FOOT: f32 = 0.3048;

/// Target (paper §6.1): walk to a target placed at random in a 120 × 80 ft arena; reached when the
/// root (the pelvis on the ground) is within 2 ft. Reward: progress towards the target each step,
/// plus `bonus` for every step that ends within reach. [`Target::respawn`] moves a reached target
/// at once, so a character earns it once per target; MPC rollouts, which keep the target fixed,
/// collect it for each step they spend inside.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    /// Arena half extents in world (x, z), centred on the origin.
    pub half_extent: Vec2,
    pub target: Vec2,
    pub reach_radius: f32,
    pub bonus: f32,
    /// A new target lies at most this far from the character (the paper: anywhere in the arena).
    pub respawn_range: f32,
}

impl Default for Target {
    fn default() -> Self {
        Self { half_extent: Vec2::new(60.0, 40.0) * FOOT, target: Vec2::new(5.0, 5.0), reach_radius: 2.0 * FOOT, bonus: 1.0, respawn_range: f32::INFINITY }
    }
}

impl Target {
    pub fn distance(&self, root: &Root) -> f32 {
        (self.target - root.position).length()
    }

    pub fn reached(&self, root: &Root) -> bool {
        self.distance(root) <= self.reach_radius
    }

    /// Reward for moving from `before` to `after`: progress, plus the bonus if `after` reaches the target.
    pub fn reward(&self, before: &Root, after: &Root) -> f32 {
        let progress = self.distance(before) - self.distance(after);
        progress + if self.reached(after) { self.bonus } else { 0.0 }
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn reward_is_progress_plus_bonus() {
        let t = Target { target: Vec2::new(0.0, 3.0), ..Target::default() };
        let a = Root::new(Vec2::ZERO, 0.0);
        let b = Root::new(Vec2::new(0.0, 1.0), 0.0);
        assert!((t.reward(&a, &b) - 1.0).abs() < 1e-6);
        assert!((t.reward(&b, &a) + 1.0).abs() < 1e-6);
        let near = Root::new(Vec2::new(0.0, 2.8), 0.0);
        assert!((t.reward(&b, &near) - (1.8 + t.bonus)).abs() < 1e-5);
    }

    #[test]
    fn respawn_stays_in_the_arena_and_in_range() {
        let mut rng = rand::rngs::SmallRng::seed_from_u64(7);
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
