//! The MVAE pose representation (paper, Section 3, "Pose Representation").
//!
//! A pose is one frame: root linear velocity on the ground and angular velocity, then joint
//! positions, joint velocities and joint orientations, all in the character's root space.
//!
//! Conventions (world Y up, 30 Hz, metres, radians):
//! - The root is the root joint projected on the ground; its heading `h` is the angle of the ground
//!   projection of the root joint's forward axis, with facing direction `(sin h, 0, cos h)`, so `h`
//!   grows in left turns.
//! - Root space is the world translated to the root and rotated by `-h` about Y: the character faces
//!   +Z, +X is its left and +Y is up.
//! - Root velocity `[dx, dz, dh]` is the root displacement of this frame measured in the *previous*
//!   frame's root space (metres per frame) and the wrapped heading change (radians per frame).
//! - Joint velocities are world displacements per frame expressed in the *current* root space.
//! - A joint orientation is two columns of its world rotation (the `forward` and `up` local axes of
//!   the import), expressed in root space: 6 numbers per joint.

use crate::tensor_file::{FileError, Result, TensorFile, TensorFileWriter};
use glam::{Mat3, Quat, Vec3};
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// Offsets of each block inside a pose vector of `3 + 12 J` numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PoseLayout {
    pub joints: usize,
}

impl PoseLayout {
    pub const ROOT_VELOCITY: Range<usize> = 0..3;

    pub fn new(joints: usize) -> Self {
        Self { joints }
    }

    pub fn dim(&self) -> usize {
        3 + 12 * self.joints
    }

    pub fn positions(&self) -> Range<usize> {
        3..3 + 3 * self.joints
    }

    pub fn velocities(&self) -> Range<usize> {
        3 + 3 * self.joints..3 + 6 * self.joints
    }

    pub fn orientations(&self) -> Range<usize> {
        3 + 6 * self.joints..3 + 12 * self.joints
    }

    /// Joint `j`'s root-space position in pose `p`.
    pub fn position(&self, p: &[f32], j: usize) -> Vec3 {
        Vec3::from_slice(&p[self.positions().start + 3 * j..])
    }

    /// Joint `j`'s root-space velocity (per frame) in pose `p`.
    pub fn velocity(&self, p: &[f32], j: usize) -> Vec3 {
        Vec3::from_slice(&p[self.velocities().start + 3 * j..])
    }

    /// Named block ranges, written into files so other tools can read the layout.
    pub fn blocks(&self) -> Vec<(&'static str, Range<usize>)> {
        vec![
            ("root_velocity", Self::ROOT_VELOCITY),
            ("joint_positions", self.positions()),
            ("joint_velocities", self.velocities()),
            ("joint_orientations", self.orientations()),
        ]
    }
}

#[derive(Serialize, Deserialize)]
struct LayoutMeta {
    dim: usize,
    joints: usize,
    blocks: Vec<(String, usize, usize)>,
}

impl PoseLayout {
    /// Its description in a model or dataset file (checked on read against the joint count).
    pub fn write(&self, w: &mut TensorFileWriter) {
        let blocks = self.blocks().into_iter().map(|(n, r)| (n.to_string(), r.start, r.end)).collect();
        w.meta_json("layout", &LayoutMeta { dim: self.dim(), joints: self.joints, blocks });
    }

    pub fn read(f: &TensorFile) -> Result<Self> {
        let m: LayoutMeta = f.meta_json("layout")?;
        let layout = PoseLayout::new(m.joints);
        if layout.dim() != m.dim {
            return Err(FileError::BadMeta { key: "layout".into(), msg: format!("dim {} != 3 + 12 * {}", m.dim, m.joints) });
        }
        Ok(layout)
    }
}

/// Wrap an angle to (-π, π].
pub fn wrap_angle(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    let w = (a + std::f32::consts::PI).rem_euclid(tau) - std::f32::consts::PI;
    if w <= -std::f32::consts::PI {
        w + tau
    } else {
        w
    }
}

/// Heading of a world direction projected on the ground: `atan2(x, z)`.
pub fn heading_of(dir: Vec3) -> f32 {
    dir.x.atan2(dir.z)
}

/// World pose of one frame: joint positions (metres) and world rotations.
#[derive(Clone, Debug, Default)]
pub struct WorldFrame {
    pub positions: Vec<Vec3>,
    pub rotations: Vec<Mat3>,
    /// The root (on the ground) and heading when the file carries them in a joint of their own
    /// (root motion, as exported files do); `None`: the root joint's ground projection.
    pub root: Option<(Vec3, f32)>,
}

/// Which joint carries the root and which of its local axes are forward and up.
#[derive(Clone, Copy, Debug)]
pub struct RootAxes {
    pub root_joint: usize,
    /// Local axis of the root joint that points where the character faces.
    pub forward: Vec3,
    /// Second local axis stored for every joint orientation.
    pub up: Vec3,
}

/// Root position on the ground and heading of one world frame.
pub fn root_of(frame: &WorldFrame, axes: &RootAxes) -> (Vec3, f32) {
    if let Some(root) = frame.root {
        return root;
    }
    ground_root(frame.positions[axes.root_joint], frame.rotations[axes.root_joint], axes.forward)
}

/// The root a joint at `position` with world rotation `rotation` gives: its ground projection,
/// and the heading of its local `forward` axis.
pub fn ground_root(position: Vec3, rotation: Mat3, forward: Vec3) -> (Vec3, f32) {
    (Vec3::new(position.x, 0.0, position.z), heading_of(rotation * forward))
}

/// Pose features for frames `1..n` of a clip (frame 0 has no previous frame to take velocities from).
pub fn features(frames: &[WorldFrame], axes: &RootAxes) -> Vec<Vec<f32>> {
    let roots: Vec<(Vec3, f32)> = frames.iter().map(|f| root_of(f, axes)).collect();
    (1..frames.len())
        .map(|t| {
            let (r0, h0) = roots[t - 1];
            let (r1, h1) = roots[t];
            let to_prev = Quat::from_rotation_y(-h0);
            let to_root = Quat::from_rotation_y(-h1);
            let to_root_m = Mat3::from_quat(to_root);
            let d = to_prev * (r1 - r0);
            let cur = &frames[t];
            let prev = &frames[t - 1];
            let j = cur.positions.len();
            let mut p = Vec::with_capacity(3 + 12 * j);
            p.extend_from_slice(&[d.x, d.z, wrap_angle(h1 - h0)]);
            for q in &cur.positions {
                p.extend_from_slice(&(to_root * (*q - r1)).to_array());
            }
            for (q, q0) in cur.positions.iter().zip(&prev.positions) {
                p.extend_from_slice(&(to_root * (*q - *q0)).to_array());
            }
            for g in &cur.rotations {
                let g = to_root_m * *g;
                p.extend_from_slice(&(g * axes.forward).to_array());
                p.extend_from_slice(&(g * axes.up).to_array());
            }
            p
        })
        .collect()
}

/// The rotation a joint's orientation feature stands for: `a` and `b` are its images of the local
/// `forward` and `up` axes, made orthonormal by Gram–Schmidt (`a` kept, as in Zhou et al.'s 6-D
/// rotations), so an output of the decoder that is not quite orthonormal gives the nearest one.
pub fn rotation_from_columns(a: Vec3, b: Vec3, axes: &RootAxes) -> Mat3 {
    let a = a.normalize_or(Vec3::Z);
    let b = (b - a * a.dot(b)).normalize_or(a.any_orthonormal_vector());
    let world = Mat3::from_cols(a, b, a.cross(b));
    let local = Mat3::from_cols(axes.forward, axes.up, axes.forward.cross(axes.up));
    world * local.transpose()
}

/// The world frame of `pose` (feature units) for a root at `origin` (on the ground) with heading
/// `heading`, which it carries as its root: the inverse of [`features`] for positions and
/// orientations.
pub fn world_frame(layout: &PoseLayout, axes: &RootAxes, pose: &[f32], origin: Vec3, heading: f32) -> WorldFrame {
    let to_world = Mat3::from_rotation_y(heading);
    let o = layout.orientations().start;
    let column = |j: usize, k: usize| Vec3::from_slice(&pose[o + 6 * j + 3 * k..]);
    WorldFrame {
        positions: (0..layout.joints).map(|j| origin + to_world * layout.position(pose, j)).collect(),
        rotations: (0..layout.joints).map(|j| to_world * rotation_from_columns(column(j, 0), column(j, 1), axes)).collect(),
        root: Some((origin, heading)),
    }
}
