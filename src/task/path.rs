//! Path follower (paper §6.3): chase a target that moves along a path with time, whatever the
//! character does, seeing it and 3 more points 15 frames apart (root space).
//!
//! The paper's figure 8 (x = A sin bt, y = A sin bt cos bt, A = 50 ft, b = 2) is traversed twice in
//! 1200 frames, 15 ft/s (4.7 m/s) on average. This data's decoder walks and runs at 0.8–3 m/s, so
//! here the target keeps the paper's shape and parametrisation at a third of its pace: one lap in
//! 1800 frames (60 s), 1.55 m/s on average, 1.05–2.25 m/s, slowing into the turns as the paper's
//! does. Other paths (a circle, a user's drawing) are resampled to a constant speed.

use super::{energy, segment_distance, Task, FOOT, FPS};
use crate::character::Root;
use crate::pose::PoseLayout;
use glam::Vec2;
use rand::rngs::SmallRng;
use rand::Rng;
use std::f32::consts::{PI, TAU};
use std::sync::Arc;

/// Points the policy sees (the paper's N = 4) ...
pub const POINTS: usize = 4;
/// ... this many frames of the path's time apart ...
pub const GAP: f32 = 15.0;
/// ... the first, the target, this many frames ahead of the path's clock (the authors' code).
pub const LEAD: f32 = 4.0;
/// Frames per lap of the training figure 8 (the paper's pace: 600).
pub const FIGURE_EIGHT_LAP: usize = 1800;

/// A closed path, one world position (x, z) per frame of time.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    samples: Vec<Vec2>,
}

impl Path {
    /// The paper's figure 8 of amplitude `a` (metres), one lap in `frames` frames.
    pub fn figure_eight(a: f32, frames: usize) -> Self {
        let samples = (0..frames)
            .map(|i| {
                // One lap is t ∈ [0, π) of the paper's t ∈ [0, 2π] with b = 2.
                let bt = 2.0 * PI * i as f32 / frames as f32;
                Vec2::new(a * bt.sin(), a * bt.sin() * bt.cos())
            })
            .collect();
        Self { samples }
    }

    /// A circle of `radius` about the origin, anticlockwise seen from above, at `speed` m/s.
    pub fn circle(radius: f32, speed: f32) -> Self {
        let n = ((TAU * radius * FPS / speed).round() as usize).max(3);
        Self { samples: (0..n).map(|i| Vec2::from_angle(TAU * i as f32 / n as f32) * radius).collect() }
    }

    /// A polyline closed back to its start, resampled to `speed` m/s; `None` when it is shorter
    /// than 2 m.
    pub fn resampled(points: &[Vec2], speed: f32) -> Option<Self> {
        let closed: Vec<Vec2> = points.iter().chain(points.first()).copied().collect();
        let lengths: Vec<f32> = closed.windows(2).map(|w| w[0].distance(w[1])).collect();
        let total: f32 = lengths.iter().sum();
        let usable = total >= 2.0 && speed > 0.0; // false for NaN too
        if !usable {
            return None;
        }
        let n = ((total * FPS / speed).round() as usize).max(2);
        let step = total / n as f32;
        let (mut samples, mut seg, mut start) = (Vec::with_capacity(n), 0, 0.0);
        for i in 0..n {
            let s = i as f32 * step;
            while seg + 1 < lengths.len() && start + lengths[seg] < s {
                start += lengths[seg];
                seg += 1;
            }
            let f = if lengths[seg] > 0.0 { ((s - start) / lengths[seg]).clamp(0.0, 1.0) } else { 0.0 };
            samples.push(closed[seg].lerp(closed[seg + 1], f));
        }
        Some(Self { samples })
    }

    pub fn samples(&self) -> &[Vec2] {
        &self.samples
    }

    /// Frames per lap.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The position at time `t` (frames, any real), interpolated and wrapping round the lap.
    pub fn at(&self, t: f32) -> Vec2 {
        let n = self.samples.len();
        let t = t.rem_euclid(n as f32);
        let i = (t as usize).min(n - 1);
        self.samples[i].lerp(self.samples[(i + 1) % n], t - i as f32)
    }

    /// Distance from `p` to the nearest point of the path.
    pub fn distance(&self, p: Vec2) -> f32 {
        let n = self.samples.len();
        (0..n).map(|i| segment_distance(p, self.samples[i], self.samples[(i + 1) % n])).fold(f32::INFINITY, f32::min)
    }

    /// Mean speed of the lap, m/s.
    pub fn mean_speed(&self) -> f32 {
        let n = self.samples.len();
        (0..n).map(|i| self.samples[i].distance(self.samples[(i + 1) % n])).sum::<f32>() * FPS / n as f32
    }
}

/// The task: progress towards the moving target in feet, a bonus for every frame within reach,
/// minus the energy penalty (the authors' weights).
#[derive(Clone, Debug, PartialEq)]
pub struct PathFollower {
    pub path: Arc<Path>,
    /// The path's clock, frames (fractional under a rate other than 1).
    pub time: f32,
    /// Path frames per simulated frame: the page's speed multiplier (training: 1, or drawn from `rates`).
    pub rate: f32,
    /// Training at several paces: each episode's `rate` drawn uniformly from this range at its
    /// start (`None`: `rate` stays as set).
    pub rates: Option<(f32, f32)>,
    pub reach_radius: f32,
    pub bonus: f32,
    pub energy_weight: f32,
    /// Frames within reach this episode.
    pub on_target: usize,
}

impl Default for PathFollower {
    fn default() -> Self {
        Self::new(Path::figure_eight(50.0 * FOOT, FIGURE_EIGHT_LAP))
    }
}

impl PathFollower {
    pub fn new(path: Path) -> Self {
        // The energy weight is the authors' 0.75 · 0.8; their action penalty (not in the paper) is left out.
        Self {
            path: Arc::new(path),
            time: 0.0,
            rate: 1.0,
            rates: None,
            reach_radius: 2.0 * FOOT,
            bonus: 2.0,
            energy_weight: 0.6,
            on_target: 0,
        }
    }

    /// The path's point `frames` ahead of the target, in the path's time.
    pub fn ahead(&self, frames: f32) -> Vec2 {
        self.path.at(self.time + self.rate * (LEAD + frames))
    }

    /// The target the character chases now.
    pub fn target(&self) -> Vec2 {
        self.ahead(0.0)
    }

    pub fn distance(&self, root: &Root) -> f32 {
        root.position.distance(self.target())
    }

    /// The path's clock at `time` and where a character starts then: on the path, facing along
    /// it; the target leads by [`LEAD`] frames.
    pub fn start_at(&mut self, time: f32) -> Root {
        self.time = time.rem_euclid(self.path.len() as f32);
        let d = self.ahead(GAP) - self.target();
        Root::new(self.path.at(self.time), d.x.atan2(d.y))
    }
}

impl Task for PathFollower {
    const NAME: &'static str = "path";
    const FEATURES: usize = 2 * POINTS;

    /// At a random time of the path (the paper: starting anywhere, facing along the path, is
    /// what lets it learn the whole path).
    fn start(&mut self, rng: &mut SmallRng) -> Root {
        let t = rng.random_range(0.0..self.path.len() as f32);
        if let Some((lo, hi)) = self.rates {
            self.rate = rng.random_range(lo..=hi);
        }
        self.start_at(t)
    }

    fn reset(&mut self, _root: &Root, _rng: &mut SmallRng) {
        self.on_target = 0;
    }

    fn observe(&self, root: &Root, out: &mut [f32]) {
        for (k, o) in out.chunks_exact_mut(2).enumerate() {
            o.copy_from_slice(&root.world_to_local_2d(self.ahead(GAP * k as f32) - root.position).to_array());
        }
    }

    /// Progress is against the target of the frame, which then moves on.
    fn step(&mut self, before: &Root, after: &Root, pose: &[f32], layout: &PoseLayout, _rng: &mut SmallRng) -> f32 {
        let progress = (self.distance(before) - self.distance(after)) / FOOT;
        let within = self.distance(after) < self.reach_radius;
        self.on_target += usize::from(within);
        self.time = (self.time + self.rate).rem_euclid(self.path.len() as f32);
        progress + if within { self.bonus } else { 0.0 } - self.energy_weight * energy(pose, layout)
    }

    fn successes(&self) -> usize {
        self.on_target
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn figure_eight_speeds_and_shape() {
        let p = Path::figure_eight(50.0 * FOOT, FIGURE_EIGHT_LAP);
        assert_eq!(p.len(), 1800);
        let s = p.samples();
        let speeds: Vec<f32> = (0..s.len()).map(|i| s[i].distance(s[(i + 1) % s.len()]) * FPS).collect();
        let (lo, hi) = speeds.iter().fold((f32::MAX, 0f32), |(a, b), &v| (a.min(v), b.max(v)));
        assert!((p.mean_speed() - 1.55).abs() < 0.03, "{}", p.mean_speed());
        assert!(lo > 1.0 && lo < 1.1 && hi > 2.2 && hi < 2.3, "{lo} {hi}");
        let max = s.iter().fold(Vec2::ZERO, |m, v| m.max(v.abs()));
        assert!((max.x - 50.0 * FOOT).abs() < 1e-3 && (max.y - 25.0 * FOOT).abs() < 1e-2, "{max}");
        // It crosses itself at the origin halfway round.
        assert!(p.at(900.0).length() < 1e-3 && p.at(0.0).length() < 1e-6);
    }

    #[test]
    fn resampling_spaces_points_evenly_and_closes_the_loop() {
        // A 4 × 2 m rectangle drawn as three sides; closing adds the fourth: 12 m at 1.5 m/s.
        let drawn = [Vec2::ZERO, Vec2::new(4.0, 0.0), Vec2::new(4.0, 2.0), Vec2::new(0.0, 2.0)];
        let p = Path::resampled(&drawn, 1.5).unwrap();
        assert_eq!(p.len(), 240);
        let s = p.samples();
        for i in 0..s.len() {
            assert!((s[i].distance(s[(i + 1) % s.len()]) - 0.05).abs() < 1e-4, "step {i}");
        }
        assert!(s[80].distance(Vec2::new(4.0, 0.0)) < 1e-4 && s[120].distance(Vec2::new(4.0, 2.0)) < 1e-4);
        assert!((p.mean_speed() - 1.5).abs() < 1e-3);
        assert!(Path::resampled(&[Vec2::ZERO, Vec2::new(0.5, 0.0)], 1.5).is_none(), "shorter than 2 m");
        assert!(Path::resampled(&[], 1.5).is_none());
        // Interpolation wraps round the lap.
        assert!(p.at(239.5).distance(Vec2::new(0.0, 0.025)) < 1e-4, "{}", p.at(239.5));
        assert!(p.at(-0.5).distance(p.at(239.5)) < 1e-5);
        // 1 m outside the first side; inside, 0.5 m from the closing side.
        assert!((p.distance(Vec2::new(2.0, -1.0)) - 1.0).abs() < 1e-5);
        assert!((p.distance(Vec2::new(0.5, 1.0)) - 0.5).abs() < 1e-5);
    }

    #[test]
    fn start_observation_and_reward_by_hand() {
        let layout = PoseLayout::new(1);
        let mut rng = SmallRng::seed_from_u64(3);
        // A straight-ish path: a long circle, 0.05 m per frame.
        let mut t = PathFollower::new(Path::circle(100.0, 1.5));
        let root = t.start(&mut rng);
        t.reset(&root, &mut rng);
        assert!(root.position.distance(t.path.at(t.time)) < 1e-4);
        // Facing along the path: the points ahead lie (nearly) straight ahead, LEAD + 15 k frames away.
        let mut obs = [0.0; 8];
        t.observe(&root, &mut obs);
        for k in 0..POINTS {
            let p = Vec2::new(obs[2 * k], obs[2 * k + 1]);
            assert!(p.x.abs() < 0.05 && (p.y - 0.05 * (LEAD + GAP * k as f32)).abs() < 0.01, "point {k}: {p}");
        }
        // Standing still within 2 ft: no progress (both ends against the frame's target), the bonus.
        let pose = vec![0.0; layout.dim()];
        let t0 = t.time;
        for _ in 0..2 {
            let r = t.step(&root, &root, &pose, &layout, &mut rng);
            assert!((r - 2.0).abs() < 1e-4, "{r}");
        }
        assert_eq!(t.on_target, 2);
        assert!((t.time - t0 - 2.0).rem_euclid(t.path.len() as f32) < 1e-3);
        // Far behind: no bonus; stepping 1 ft towards the target earns 1 ft of progress (less the target's move).
        let far = Root::new(t.target() - Vec2::new(3.0, 0.0), 0.0);
        let nearer = Root::new(far.position + Vec2::new(FOOT, 0.0), 0.0);
        let before = t.clone();
        let r = t.step(&far, &nearer, &pose, &layout, &mut rng);
        assert!((r - (before.distance(&far) - before.distance(&nearer)) / FOOT).abs() < 1e-4 && r > 0.9, "{r}");
        assert_eq!(t.on_target, 2);
    }

    #[test]
    fn paces_are_drawn_per_episode_within_the_range() {
        let mut rng = SmallRng::seed_from_u64(4);
        let mut t = PathFollower { rate: 1.3, ..PathFollower::default() };
        t.start(&mut rng);
        assert_eq!(t.rate, 1.3, "no range: the rate as set");
        t.rates = Some((1.0, 1.7));
        let rates: Vec<f32> = (0..50)
            .map(|_| {
                t.start(&mut rng);
                t.rate
            })
            .collect();
        assert!(rates.iter().all(|r| (1.0..=1.7).contains(r)));
        let (lo, hi) = rates.iter().fold((f32::MAX, 0f32), |(a, b), &r| (a.min(r), b.max(r)));
        assert!(lo < 1.1 && hi > 1.6, "{lo} {hi}");
        // The points observed are the rate's distance apart along the path: the policy sees the pace.
        t.rate = 1.5;
        let (a, b) = (t.ahead(0.0), t.ahead(GAP));
        assert!((a.distance(b) - t.path.at(t.time + 1.5 * LEAD).distance(t.path.at(t.time + 1.5 * (LEAD + GAP)))).abs() < 1e-5);
    }
}
