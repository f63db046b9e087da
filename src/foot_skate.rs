//! Foot skate (paper Table 1, MANN's measure): how far a foot slides while it is near the ground.
//! The trainer's evaluations and the page's live readouts measure it the same way.

use crate::character::Root;
use crate::dataset::{Clip, Dataset};
use crate::skeleton::Skeleton;
use glam::{Vec2, Vec3};

/// The paper's foot-skate height threshold H (MANN's measure), metres.
pub const SKATE_HEIGHT: f32 = 0.033;

/// Toe joints (or feet, if no joint is named like a toe): the contacts foot skating is measured on.
pub fn foot_joints(sk: &Skeleton) -> Vec<usize> {
    let find = |w: &str| -> Vec<usize> { (0..sk.len()).filter(|&j| sk.names[j].to_lowercase().contains(w)).collect() };
    let toes = find("toe");
    if toes.is_empty() {
        find("foot")
    } else {
        toes
    }
}

/// One foot between two frames: horizontal displacement and mean height above the stance height (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootStep {
    pub displacement: f32,
    pub height: f32,
}

impl FootStep {
    pub fn new(a: Vec3, b: Vec3, stance: f32) -> Self {
        Self { displacement: Vec2::new(b.x - a.x, b.z - a.z).length(), height: (0.5 * (a.y + b.y) - stance).max(0.0) }
    }

    /// Foot skate with threshold `h_max`: the displacement weighted by `2 − 2^{h/H}` while `h < H`.
    pub fn skate(&self, h_max: f32) -> f32 {
        if self.height >= h_max {
            0.0
        } else {
            self.displacement * (2.0 - 2f32.powf(self.height / h_max))
        }
    }
}

/// Mean foot skate in cm per foot and frame.
pub fn mean_skate_cm(steps: &[FootStep], h_max: f32) -> f64 {
    100.0 * steps.iter().map(|s| s.skate(h_max) as f64).sum::<f64>() / steps.len().max(1) as f64
}

/// The threshold H for which `steps` skate `target_cm` on average (bisection: skate grows with H),
/// clamped to [1 mm, 1 m].
pub fn calibrated_threshold(steps: &[FootStep], target_cm: f64) -> f32 {
    let (mut lo, mut hi) = (0.001f32, 1.0f32);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if mean_skate_cm(steps, mid) < target_cm {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The feet's median height while nearly still (less than 5 mm per frame) in the mocap: the height
/// skate is measured from.
pub fn stance_height(d: &Dataset, feet: &[usize]) -> f32 {
    let mut hs = Vec::new();
    for_each_step(
        d,
        |c| !c.is_synthetic(),
        |p, j| {
            for &f in feet {
                if Vec2::new(j[f].x - p[f].x, j[f].z - p[f].z).length() < 0.005 {
                    hs.push(j[f].y);
                }
            }
        },
    );
    if hs.is_empty() {
        return 0.0;
    }
    hs.sort_by(f32::total_cmp);
    hs[hs.len() / 2]
}

/// Call `f(previous, current)` with the world joints of every pair of consecutive frames of the
/// clips `keep` accepts.
fn for_each_step(d: &Dataset, keep: impl Fn(&Clip) -> bool, mut f: impl FnMut(&[Vec3], &[Vec3])) {
    for c in d.clips.iter().filter(|c| keep(c)) {
        let mut root = Root::default();
        let mut prev: Option<Vec<Vec3>> = None;
        for i in c.start..c.end {
            root.integrate(d.frame(i));
            let j = root.world_joints(&d.layout, d.frame(i));
            if let Some(p) = &prev {
                f(p, &j);
            }
            prev = Some(j);
        }
    }
}

/// The foot skate (cm per foot and frame) of `feet` standing at `stance`, at threshold `h_max`, in
/// the dataset's clips that `keep` accepts.
pub fn clips_skate_cm(d: &Dataset, keep: impl Fn(&Clip) -> bool, feet: &[usize], stance: f32, h_max: f32) -> f64 {
    let mut steps = Vec::new();
    for_each_step(d, keep, |p, j| steps.extend(feet.iter().map(|&f| FootStep::new(p[f], j[f], stance))));
    mean_skate_cm(&steps, h_max)
}

/// The mocap's own foot skate: [`clips_skate_cm`] of the captured clips (not the synthesised ones).
pub fn mocap_skate_cm(d: &Dataset, feet: &[usize], stance: f32, h_max: f32) -> f64 {
    clips_skate_cm(d, |c| !c.is_synthetic(), feet, stance, h_max)
}

/// The foot joints skate is measured on, their stance height in the mocap, and the mocap's own
/// skate to compare with.
#[derive(Clone, Debug)]
pub struct Feet {
    pub joints: Vec<usize>,
    pub stance: f32,
    pub mocap_skate_cm: f64,
}

impl Feet {
    pub fn of(data: &Dataset) -> Self {
        let joints = foot_joints(&data.skeleton);
        let stance = stance_height(data, &joints);
        let mocap_skate_cm = mocap_skate_cm(data, &joints, stance, SKATE_HEIGHT);
        Self { joints, stance, mocap_skate_cm }
    }

    /// The steps of every foot from world joints `before` to `after`.
    pub fn steps<'a>(&'a self, before: &'a [Vec3], after: &'a [Vec3]) -> impl Iterator<Item = FootStep> + 'a {
        self.joints.iter().map(move |&f| FootStep::new(before[f], after[f], self.stance))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A foot sliding 1 cm per frame on the ground, then lifted to 5 cm and sliding as fast.
    fn sliding_foot() -> Vec<FootStep> {
        let at = |t: usize, h: f32| Vec3::new(0.01 * t as f32, h, 0.0);
        let mut steps: Vec<FootStep> = (0..10).map(|t| FootStep::new(at(t, 0.02), at(t + 1, 0.02), 0.02)).collect();
        steps.extend((10..20).map(|t| FootStep::new(at(t, 0.07), at(t + 1, 0.07), 0.02)));
        steps
    }

    #[test]
    fn skate_counts_planted_sliding_only() {
        let steps = sliding_foot();
        // Planted half: full weight 2 − 2⁰ = 1, so 1 cm per frame; lifted half (5 cm ≥ H): nothing.
        assert!((mean_skate_cm(&steps, SKATE_HEIGHT) - 0.5).abs() < 1e-6);
        // Half way up the threshold the weight is 2 − √2.
        let half = FootStep::new(Vec3::ZERO, Vec3::new(0.01, 0.0, 0.0), -0.5 * SKATE_HEIGHT);
        assert!((half.skate(SKATE_HEIGHT) - 0.01 * (2.0 - 2f32.sqrt())).abs() < 1e-7);
        // Vertical motion is not skating.
        assert_eq!(FootStep::new(Vec3::ZERO, Vec3::new(0.0, 0.01, 0.0), 0.0).skate(SKATE_HEIGHT), 0.0);
    }

    #[test]
    fn calibrated_threshold_reproduces_the_target_skate() {
        let steps = sliding_foot();
        // The lifted frames start counting above 5 cm: a target between 0.5 and 1 cm needs H > 5 cm.
        let h = calibrated_threshold(&steps, 0.6);
        assert!(h > 0.05, "{h}");
        assert!((mean_skate_cm(&steps, h) - 0.6).abs() < 1e-4);
        assert!(calibrated_threshold(&steps, 0.3) < 0.05);
    }
}
