//! Acyclic actions (paper, "Acyclic Motions"): what shows in a pose that an action happened, so
//! that a triggered action can be counted as done (`trainer eval-actions`, which measures the
//! mocap clips of each type with the same test) and the page can say so.

use crate::pose::PoseLayout;
use crate::skeleton::{side_of, Side, Skeleton};

/// A kick: a foot joint this high above the ground (m), in front of the hips. The data's runs lift
/// a foot as high behind them (1.1 % of the locomotion frames, 163 of its 1,792 clips, all 0.15 m
/// or more behind the hips); its kicks above this height are 0.45 m in front of them at the median.
pub const KICK_FOOT_HEIGHT: f32 = 0.5;
/// A slash: a hand this far in front of the chest (m, along the facing direction). The data's
/// slashes reach 0.45–0.46 m, its locomotion at most 0.42 (a running arm's swing).
pub const REACH: f32 = 0.4;
/// A punch: a hand this far from the chest across the ground, in any direction (m). One of the
/// data's two punch takes throws its punches to the side (0.33 m in front, 0.55 m away); both
/// reach 0.55–0.56 m, its locomotion at most 0.46 and its slashes 0.47.
pub const PUNCH_REACH: f32 = 0.5;

/// The test of one action type on a pose (joint positions in root space: y up, z forward).
#[derive(Clone, Debug, PartialEq)]
pub enum Signature {
    /// Every one of these hands above the head joint (the raise-up actions).
    HandsAboveHead { hands: Vec<usize>, head: usize },
    /// Any of these foot joints above [`KICK_FOOT_HEIGHT`] and in front of the hips.
    FootAbove { feet: Vec<usize>, hips: usize },
    /// Any of these hands [`REACH`] in front of the chest.
    HandInFront { hands: Vec<usize>, chest: usize },
    /// Any of these hands [`PUNCH_REACH`] from the chest across the ground.
    HandAway { hands: Vec<usize>, chest: usize },
}

impl Signature {
    /// The signature of a motion type by its name (data/subsets/motion-types.txt): `raise-left`,
    /// `raise-right`, `raise-both`, `kick`, `punch`, `slash`. `None` for locomotion, for other
    /// names and for a skeleton without the joints (hands, head, chest, feet, found by name).
    pub fn of(motion_type: &str, skeleton: &Skeleton) -> Option<Self> {
        let named =
            |part: &str| -> Vec<usize> { (0..skeleton.len()).filter(|&j| skeleton.names[j].to_lowercase().contains(part)).collect() };
        let hands = named("hand");
        let hand = |side: Side| hands.iter().copied().filter(|&j| side_of(&skeleton.names[j]) == side).collect::<Vec<_>>();
        let head = named("head").first().copied();
        let chest = named("chest").first().or(named("spine").last()).copied();
        let hips = named("hips").first().copied().or((!skeleton.is_empty()).then_some(0));
        let feet = named("toe").into_iter().chain(named("foot")).collect::<Vec<_>>();
        let some = |v: Vec<usize>| Some(v).filter(|v| !v.is_empty());
        match motion_type {
            "raise-left" => Some(Self::HandsAboveHead { hands: some(hand(Side::Left))?, head: head? }),
            "raise-right" => Some(Self::HandsAboveHead { hands: some(hand(Side::Right))?, head: head? }),
            "raise-both" => {
                let both = [some(hand(Side::Left))?, some(hand(Side::Right))?].concat();
                Some(Self::HandsAboveHead { hands: both, head: head? })
            }
            "kick" => Some(Self::FootAbove { feet: some(feet)?, hips: hips? }),
            "slash" => Some(Self::HandInFront { hands: some(hands.clone())?, chest: chest? }),
            "punch" => Some(Self::HandAway { hands: some(hands.clone())?, chest: chest? }),
            _ => None,
        }
    }

    /// Whether `pose` (feature units) shows the action.
    pub fn shows(&self, layout: &PoseLayout, pose: &[f32]) -> bool {
        let at = |j: usize| layout.position(pose, j);
        match self {
            Self::HandsAboveHead { hands, head } => hands.iter().all(|&h| at(h).y > at(*head).y),
            Self::FootAbove { feet, hips } => feet.iter().any(|&f| at(f).y > KICK_FOOT_HEIGHT && at(f).z > at(*hips).z),
            Self::HandInFront { hands, chest } => hands.iter().any(|&h| at(h).z - at(*chest).z > REACH),
            Self::HandAway { hands, chest } => hands.iter().any(|&h| {
                let d = at(h) - at(*chest);
                d.x.hypot(d.z) > PUNCH_REACH
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Joints of the Bandai-Namco skeleton that the signatures read, placed by hand.
    fn skeleton() -> Skeleton {
        let names = ["Hips", "Chest", "Head", "Hand_L", "Hand_R", "Toes_L", "Toes_R"];
        Skeleton { names: names.map(String::from).to_vec(), parents: vec![-1, 0, 1, 1, 1, 0, 0], bone_lengths: vec![0.0; 7], rig: None }
    }

    /// A standing pose with the joints at these root-space positions.
    fn pose(layout: &PoseLayout, at: &[(usize, [f32; 3])]) -> Vec<f32> {
        let mut p = vec![0.0; layout.dim()];
        let standing =
            [[0.0, 1.0, 0.0], [0.0, 1.3, 0.0], [0.0, 1.6, 0.0], [0.2, 0.9, 0.0], [-0.2, 0.9, 0.0], [0.1, 0.0, 0.1], [-0.1, 0.0, 0.1]];
        for (j, v) in standing.iter().enumerate() {
            let v = at.iter().find(|(k, _)| *k == j).map_or(*v, |(_, v)| *v);
            p[layout.positions().start + 3 * j..][..3].copy_from_slice(&v);
        }
        p
    }

    #[test]
    fn each_signature_by_hand() {
        let (s, layout) = (skeleton(), PoseLayout::new(7));
        let sig = |t: &str| Signature::of(t, &s).unwrap();
        let standing = pose(&layout, &[]);
        for t in ["raise-left", "raise-right", "raise-both", "kick", "punch", "slash"] {
            assert!(!sig(t).shows(&layout, &standing), "{t} shows standing");
        }
        let left_up = pose(&layout, &[(3, [0.2, 1.8, 0.0])]);
        assert!(sig("raise-left").shows(&layout, &left_up));
        assert!(!sig("raise-right").shows(&layout, &left_up) && !sig("raise-both").shows(&layout, &left_up));
        let both_up = pose(&layout, &[(3, [0.2, 1.8, 0.0]), (4, [-0.2, 1.7, 0.0])]);
        assert!(sig("raise-both").shows(&layout, &both_up) && sig("raise-right").shows(&layout, &both_up));
        assert!(sig("kick").shows(&layout, &pose(&layout, &[(6, [-0.1, 0.55, 0.5])])));
        assert!(!sig("kick").shows(&layout, &pose(&layout, &[(6, [-0.1, 0.45, 0.5])])));
        // A running foot as high behind the hips is no kick.
        assert!(!sig("kick").shows(&layout, &pose(&layout, &[(6, [-0.1, 0.55, -0.3])])));
        assert!(sig("slash").shows(&layout, &pose(&layout, &[(4, [-0.1, 1.3, 0.45])])));
        assert!(!sig("slash").shows(&layout, &pose(&layout, &[(4, [-0.1, 1.3, 0.35])])));
        // A punch to the side counts (0.52 m away, 0.3 in front); one 0.45 m ahead does not.
        assert!(sig("punch").shows(&layout, &pose(&layout, &[(4, [-0.42, 1.3, 0.3])])));
        assert!(!sig("punch").shows(&layout, &pose(&layout, &[(4, [-0.1, 1.3, 0.45])])));
        assert!(!sig("slash").shows(&layout, &pose(&layout, &[(4, [-0.42, 1.3, 0.3])])));
        assert_eq!(Signature::of("locomotion", &s), None);
        let headless = Skeleton { names: s.names.iter().map(|n| n.replace("Head", "Top")).collect(), ..s.clone() };
        assert_eq!(Signature::of("raise-left", &headless), None);
    }
}
