//! The divergence guard: a predicted pose that stopped being a body — not finite, its bones
//! stretched or shrunk, or a joint flung far from the root. Whoever steps characters checks it
//! (the page's cells and the policy environments reset such a character to a mocap pose; the
//! evaluations count it), so one bad prediction never poisons a camera, a plot or a gradient.

use crate::character::Root;
use crate::pose::PoseLayout;
use crate::skeleton::Skeleton;
use glam::Vec3;

/// Mean bone-length error (metres) beyond which a pose has diverged. The shipped decoder's
/// random walks stay near 1 cm (`assets/mvae-eval.json`).
pub const MAX_BONE_ERROR: f32 = 0.10;
/// A joint farther than this from the root (metres) has been flung away.
pub const MAX_JOINT_DISTANCE: f32 = 3.0;

/// Mean |bone length − skeleton bone length| over the bones of one frame's `joints` (metres; any
/// frame of reference).
pub fn bone_error(sk: &Skeleton, joints: &[Vec3]) -> f32 {
    let bones: Vec<f32> = (0..sk.len())
        .filter(|&j| sk.parents[j] >= 0)
        .map(|j| ((joints[j] - joints[sk.parents[j] as usize]).length() - sk.bone_lengths[j]).abs())
        .collect();
    bones.iter().sum::<f32>() / bones.len().max(1) as f32
}

/// Why `pose` (feature units) counts as diverged, if it does.
pub fn divergence(sk: &Skeleton, layout: &PoseLayout, pose: &[f32]) -> Option<&'static str> {
    if pose.iter().any(|v| !v.is_finite()) {
        return Some("non-finite pose");
    }
    let joints: Vec<Vec3> = (0..layout.joints).map(|j| layout.position(pose, j)).collect();
    if joints.iter().any(|p| p.length() > MAX_JOINT_DISTANCE) {
        Some("joint far from the root")
    } else if bone_error(sk, &joints) > MAX_BONE_ERROR {
        Some("bone-length error")
    } else {
        None
    }
}

/// Whether a character in `pose` at `root` has diverged: its pose ([`divergence`]) or its root
/// stopped being a body or a place.
pub fn character_diverged(sk: &Skeleton, layout: &PoseLayout, pose: &[f32], root: &Root) -> bool {
    divergence(sk, layout, pose).is_some() || !(root.position.is_finite() && root.heading.is_finite())
}

/// Where a diverged character starts again: where it stood, or the origin if its root was lost too.
pub fn restart_root(root: Root) -> Root {
    if root.position.is_finite() && root.heading.is_finite() {
        root
    } else {
        Root::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn divergence_names_its_reason() {
        let layout = PoseLayout::new(2);
        let sk = Skeleton { names: vec!["Hips".into(), "Head".into()], parents: vec![-1, 0], bone_lengths: vec![0.0, 0.5], rig: None };
        let mut pose = vec![0.0; layout.dim()];
        pose[layout.positions().start + 4] = 0.5; // head 0.5 m above the hips
        assert_eq!(divergence(&sk, &layout, &pose), None);
        let mut long = pose.clone();
        long[layout.positions().start + 4] = 0.7;
        assert_eq!(divergence(&sk, &layout, &long), Some("bone-length error"));
        let mut far = pose.clone();
        far[layout.positions().start] = 3.5;
        far[layout.positions().start + 3] = 3.5;
        assert_eq!(divergence(&sk, &layout, &far), Some("joint far from the root"));
        pose[0] = f32::NAN;
        assert_eq!(divergence(&sk, &layout, &pose), Some("non-finite pose"));
    }

    #[test]
    fn a_lost_root_diverges_and_restarts_at_the_origin() {
        let layout = PoseLayout::new(1);
        let sk = Skeleton { names: vec!["Hips".into()], parents: vec![-1], bone_lengths: vec![0.0], rig: None };
        let pose = vec![0.0; layout.dim()];
        let here = Root::new(glam::Vec2::new(1.0, 2.0), 0.5);
        assert!(!character_diverged(&sk, &layout, &pose, &here));
        assert_eq!(restart_root(here), here);
        let lost = Root::new(glam::Vec2::new(f32::NAN, 2.0), 0.5);
        assert!(character_diverged(&sk, &layout, &pose, &lost));
        assert_eq!(restart_root(lost), Root::default());
        assert!(character_diverged(&sk, &layout, &pose, &Root::new(glam::Vec2::ZERO, f32::INFINITY)));
    }
}
