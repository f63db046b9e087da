//! The skeleton: joint names, parent indices and bone lengths (metres), and the BVH rig they came
//! from when there is one.

use crate::bvh::Rig;
use crate::tensor_file::{FileError, Result, TensorFile, TensorFileWriter};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    pub names: Vec<String>,
    /// Index of each joint's parent, `-1` for the root.
    pub parents: Vec<i32>,
    /// Distance from each joint to its parent in metres (0 for the root).
    pub bone_lengths: Vec<f32>,
    /// The BVH hierarchy of the import, for writing motion back as BVH; `None` in files written
    /// before export existed.
    pub rig: Option<Rig>,
}

/// Which side of the body a joint is on, read from its name (`_L`/`_R`, `Left`/`Right`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
    Centre,
}

const SIDE_MARKERS: [(&str, &str); 4] = [("_L", "_R"), ("Left", "Right"), ("_l", "_r"), ("left", "right")];

impl Skeleton {
    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    pub fn side(&self, joint: usize) -> Side {
        side_of(&self.names[joint])
    }

    /// For each joint, the index of its left/right mate (itself for centre joints).
    pub fn mates(&self) -> Vec<usize> {
        mates_of(&self.names)
    }
}

pub fn side_of(name: &str) -> Side {
    for (l, r) in SIDE_MARKERS {
        if name.contains(l) {
            return Side::Left;
        }
        if name.contains(r) {
            return Side::Right;
        }
    }
    Side::Centre
}

/// The name of the mirrored joint: `Hand_L` ↔ `Hand_R`, `LeftArm` ↔ `RightArm`.
pub fn mirrored_name(name: &str) -> String {
    for (l, r) in SIDE_MARKERS {
        if name.contains(l) {
            return name.replacen(l, r, 1);
        }
        if name.contains(r) {
            return name.replacen(r, l, 1);
        }
    }
    name.to_string()
}

/// Other names the same joint goes by in common rigs (Mixamo, CMU, Unreal), for files on another
/// skeleton: each name of the training data's left side with its alternatives; the right side
/// follows by [`mirrored_name`]. docs/formats.md lists them.
pub const JOINT_ALIASES: [(&str, &[&str]); 9] = [
    ("Chest", &["Spine1", "Spine2", "spine_02", "Chest"]),
    ("Shoulder_L", &["LeftShoulder", "LeftCollar", "clavicle_l"]),
    ("UpperArm_L", &["LeftArm", "LeftUpArm", "upperarm_l"]),
    ("LowerArm_L", &["LeftForeArm", "LeftLowArm", "lowerarm_l"]),
    ("Hand_L", &["LeftHand", "hand_l"]),
    ("UpperLeg_L", &["LeftUpLeg", "LeftThigh", "thigh_l"]),
    ("LowerLeg_L", &["LeftLeg", "LeftLowLeg", "LeftShin", "calf_l"]),
    ("Foot_L", &["LeftFoot", "foot_l"]),
    ("Toes_L", &["LeftToeBase", "LeftToe", "ball_l"]),
];

/// The index in `names` of the joint called `wanted`: the same name, else the same ignoring
/// case, else one of its [`JOINT_ALIASES`] (ignoring case).
pub fn find_joint(names: &[&str], wanted: &str) -> Option<usize> {
    let same = |a: &str| names.iter().position(|n| n.eq_ignore_ascii_case(a));
    if let Some(i) = names.iter().position(|n| *n == wanted).or_else(|| same(wanted)) {
        return Some(i);
    }
    let (left, mirrored) = match JOINT_ALIASES.iter().find(|(n, _)| *n == wanted) {
        Some(a) => (a, false),
        None => (JOINT_ALIASES.iter().find(|(n, _)| mirrored_name(n) == wanted)?, true),
    };
    left.1.iter().map(|a| if mirrored { mirrored_name(a) } else { a.to_string() }).find_map(|a| same(&a))
}

/// Mate index for every joint; a joint whose mirrored name does not exist is its own mate.
pub fn mates_of(names: &[String]) -> Vec<usize> {
    names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let m = mirrored_name(n);
            names.iter().position(|x| *x == m).unwrap_or(i)
        })
        .collect()
}

impl Skeleton {
    /// Its tensors and metadata in a model or dataset file.
    pub fn write(&self, w: &mut TensorFileWriter) {
        let parents: Vec<i64> = self.parents.iter().map(|p| *p as i64).collect();
        w.i64("parents", &[parents.len()], &parents)
            .f32("bone_lengths", &[self.bone_lengths.len()], &self.bone_lengths)
            .meta_json("joint_names", &self.names);
        if let Some(rig) = &self.rig {
            w.meta_json("bvh_rig", rig);
        }
    }

    pub fn read(f: &TensorFile) -> Result<Self> {
        let names: Vec<String> = f.meta_json("joint_names")?;
        let j = names.len();
        let parents = f.i64("parents")?;
        if parents.shape != [j] {
            return Err(FileError::Shape { name: "parents".into(), got: parents.shape.clone(), expected: vec![j] });
        }
        let parents: Vec<i32> = parents.data.iter().map(|p| *p as i32).collect();
        if parents.iter().enumerate().any(|(i, p)| *p >= i as i32 || *p < -1) {
            return Err(FileError::Invalid("each joint's parent must come before it".into()));
        }
        let bone_lengths = f.f32_shaped("bone_lengths", &[j])?.data.clone();
        let rig: Option<Rig> = if f.meta("bvh_rig").is_ok() { Some(f.meta_json("bvh_rig")?) } else { None };
        if let Some(rig) = &rig {
            let rig_names: Vec<&str> = rig.joints.iter().skip(rig.first).map(|j| j.name.as_str()).collect();
            if rig.first > rig.joints.len() || rig_names != names.iter().map(String::as_str).collect::<Vec<_>>() || rig.root_joint >= j {
                return Err(FileError::BadMeta { key: "bvh_rig".into(), msg: "its pose joints are not the skeleton's".into() });
            }
        }
        Ok(Self { names, parents, bone_lengths, rig })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mates_swap_both_naming_styles() {
        let names: Vec<String> =
            ["Hips", "UpperLeg_L", "UpperLeg_R", "LeftHand", "RightHand", "Spine"].iter().map(|s| s.to_string()).collect();
        assert_eq!(mates_of(&names), vec![0, 2, 1, 4, 3, 5]);
        assert_eq!(side_of("Toes_R"), Side::Right);
        assert_eq!(side_of("LeftFoot"), Side::Left);
        assert_eq!(side_of("Head"), Side::Centre);
    }

    #[test]
    fn joints_are_found_by_name_case_or_alias() {
        let mixamo = ["Hips", "spine", "Spine1", "LeftUpLeg", "RightUpLeg", "RightToeBase", "calf_r"];
        assert_eq!(find_joint(&mixamo, "Hips"), Some(0));
        assert_eq!(find_joint(&mixamo, "Spine"), Some(1), "case");
        assert_eq!(find_joint(&mixamo, "Chest"), Some(2));
        assert_eq!(find_joint(&mixamo, "UpperLeg_L"), Some(3));
        assert_eq!(find_joint(&mixamo, "UpperLeg_R"), Some(4), "the right side by mirroring the left's aliases");
        assert_eq!(find_joint(&mixamo, "Toes_R"), Some(5));
        assert_eq!(find_joint(&mixamo, "LowerLeg_R"), Some(6), "Unreal's calf_r");
        assert_eq!(find_joint(&mixamo, "Head"), None);
    }
}
