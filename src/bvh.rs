//! BVH motion capture: parser, forward kinematics, and the way back (world frames → channels →
//! text), so the trainer's import, its `generate` and the page read and write the same files.
//!
//! Handles any hierarchy, any channel order and any rotation order: a joint's local rotation is the
//! product of its rotation channels in the order written (`Zrotation Xrotation Yrotation` gives
//! `Rz · Rx · Ry`), acting on column vectors. A position channel replaces that axis of the
//! joint's OFFSET. Every error names the file and line.

use crate::pose::{ground_root, RootAxes, WorldFrame};
use crate::skeleton::find_joint;
use glam::{EulerRot, Mat3, Quat, Vec3};
use serde::{Deserialize, Serialize};
use std::fmt;

#[derive(Debug, Clone, PartialEq)]
pub struct BvhError {
    pub file: String,
    pub line: usize,
    pub msg: String,
}

impl fmt::Display for BvhError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.msg)
    }
}

impl std::error::Error for BvhError {}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Channel {
    Position(usize),
    Rotation(usize),
}

impl Channel {
    /// The name a file writes: `Xposition`, `Zrotation`.
    pub fn name(&self) -> String {
        match *self {
            Channel::Position(a) => format!("{}position", AXES[a]),
            Channel::Rotation(a) => format!("{}rotation", AXES[a]),
        }
    }

    fn parse(s: &str) -> Option<Self> {
        let axis = match s.chars().next()?.to_ascii_lowercase() {
            'x' => 0,
            'y' => 1,
            'z' => 2,
            _ => return None,
        };
        match &s[1..].to_ascii_lowercase()[..] {
            "position" => Some(Channel::Position(axis)),
            "rotation" => Some(Channel::Rotation(axis)),
            _ => None,
        }
    }
}

const AXES: [char; 3] = ['X', 'Y', 'Z'];

impl From<Channel> for String {
    fn from(c: Channel) -> String {
        c.name()
    }
}

impl TryFrom<String> for Channel {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        Channel::parse(&s).ok_or_else(|| format!("unknown channel `{s}`"))
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    pub name: String,
    pub parent: Option<usize>,
    /// In the file's units.
    pub offset: [f32; 3],
    pub channels: Vec<Channel>,
    /// The offset of the joint's `End Site`, if it has one (the first, if several).
    #[serde(default)]
    pub end_site: Option<[f32; 3]>,
    /// Line of the joint's declaration, for error messages.
    #[serde(skip)]
    pub line: usize,
}

#[derive(Clone, Debug)]
pub struct Bvh {
    pub joints: Vec<Joint>,
    pub frame_time: f32,
    /// `[frames, num_channels]` row major, in the file's units (degrees for rotations).
    pub motion: Vec<f32>,
    pub num_channels: usize,
}

struct Tokens<'a> {
    file: &'a str,
    items: Vec<(usize, &'a str)>,
    pos: usize,
    last_line: usize,
}

impl<'a> Tokens<'a> {
    fn err(&self, line: usize, msg: impl Into<String>) -> BvhError {
        BvhError { file: self.file.to_string(), line, msg: msg.into() }
    }

    fn next(&mut self, what: &str) -> Result<(usize, &'a str), BvhError> {
        let t = self
            .items
            .get(self.pos)
            .copied()
            .ok_or_else(|| self.err(self.last_line, format!("unexpected end of file, expected {what}")))?;
        self.pos += 1;
        Ok(t)
    }

    fn expect(&mut self, word: &str) -> Result<usize, BvhError> {
        let (line, t) = self.next(&format!("`{word}`"))?;
        if !t.eq_ignore_ascii_case(word) {
            return Err(self.err(line, format!("expected `{word}`, found `{t}`")));
        }
        Ok(line)
    }

    fn number(&mut self, what: &str) -> Result<f32, BvhError> {
        let (line, t) = self.next(what)?;
        finite(t).ok_or_else(|| self.err(line, format!("expected a finite number for {what}, found `{t}`")))
    }
}

/// A finite number: `str::parse` also reads `nan` and `inf`, which no motion file means.
fn finite(t: &str) -> Option<f32> {
    t.parse::<f32>().ok().filter(|v| v.is_finite())
}

/// Joints nested deeper than this are an error rather than a deep recursion (skeletons have ~10).
const MAX_DEPTH: usize = 64;

impl Bvh {
    pub fn parse(text: &str, file: &str) -> Result<Self, BvhError> {
        let lines: Vec<&str> = text.lines().collect();
        let motion_idx = lines.iter().position(|l| l.trim().eq_ignore_ascii_case("MOTION"));
        // Hierarchy: the token stream up to the MOTION keyword.
        let header = &lines[..motion_idx.unwrap_or(lines.len())];
        let items = header.iter().enumerate().flat_map(|(i, l)| l.split_whitespace().map(move |t| (i + 1, t))).collect();
        let mut tk = Tokens { file, items, pos: 0, last_line: header.len().max(1) };
        tk.expect("HIERARCHY")?;
        let mut joints = Vec::new();
        let line = tk.expect("ROOT")?;
        parse_joint(&mut tk, &mut joints, None, line, 0)?;
        if let Some(&(line, t)) = tk.items.get(tk.pos) {
            return Err(tk.err(line, format!("unexpected `{t}` after the hierarchy (a second ROOT is not supported)")));
        }
        let Some(motion_idx) = motion_idx else {
            return Err(tk.err(lines.len(), "no MOTION section"));
        };
        // Motion: `Frames: n`, `Frame Time: t`, then one line of values per frame.
        let mut l = motion_idx + 1; // index of the next line to read
        let mut next_line = |what: &str| -> Result<(usize, &str), BvhError> {
            while l < lines.len() {
                let s = lines[l].trim();
                l += 1;
                if !s.is_empty() {
                    return Ok((l, s));
                }
            }
            Err(BvhError { file: file.into(), line: lines.len(), msg: format!("file ends before {what}") })
        };
        let (fl, frames_line) = next_line("`Frames:`")?;
        let frames: usize = frames_line.strip_prefix("Frames:").and_then(|s| s.trim().parse().ok()).ok_or_else(|| BvhError {
            file: file.into(),
            line: fl,
            msg: format!("expected `Frames: <count>`, found `{frames_line}`"),
        })?;
        if frames == 0 {
            return Err(BvhError { file: file.into(), line: fl, msg: "the clip has zero frames".into() });
        }
        // Each frame is a line: a count beyond the file's lines is an error, not an allocation.
        if frames > lines.len() - fl {
            return Err(BvhError {
                file: file.into(),
                line: fl,
                msg: format!("`Frames: {frames}` but only {} lines follow", lines.len() - fl),
            });
        }
        let (tl, time_line) = next_line("`Frame Time:`")?;
        let frame_time: f32 =
            time_line.strip_prefix("Frame Time:").and_then(|s| finite(s.trim())).filter(|t: &f32| *t > 0.0).ok_or_else(|| BvhError {
                file: file.into(),
                line: tl,
                msg: format!("expected `Frame Time: <seconds>`, found `{time_line}`"),
            })?;
        let num_channels: usize = joints.iter().map(|j: &Joint| j.channels.len()).sum();
        let mut motion = Vec::with_capacity(frames * num_channels);
        for f in 0..frames {
            let (ln, s) = next_line(&format!("frame {} of {frames} (truncated MOTION block)", f + 1))?;
            let before = motion.len();
            for tok in s.split_whitespace() {
                let v = finite(tok).ok_or_else(|| BvhError {
                    file: file.into(),
                    line: ln,
                    msg: format!("non-numeric or non-finite value `{tok}` in frame {}", f + 1),
                })?;
                motion.push(v);
            }
            let got = motion.len() - before;
            if got != num_channels {
                return Err(BvhError {
                    file: file.into(),
                    line: ln,
                    msg: format!("frame {} has {got} values, the hierarchy has {num_channels} channels", f + 1),
                });
            }
        }
        Ok(Self { joints, frame_time, motion, num_channels })
    }

    pub fn num_frames(&self) -> usize {
        self.motion.len() / self.num_channels.max(1)
    }

    fn frame_values(&self, f: usize) -> &[f32] {
        &self.motion[f * self.num_channels..(f + 1) * self.num_channels]
    }

    /// True if every channel of joint `j` is zero in every frame.
    pub fn joint_is_static(&self, j: usize) -> bool {
        let start: usize = self.joints[..j].iter().map(|x| x.channels.len()).sum();
        let n = self.joints[j].channels.len();
        (0..self.num_frames()).all(|f| self.frame_values(f)[start..start + n].iter().all(|v| *v == 0.0))
    }

    /// World joint positions (scaled by `scale`, e.g. cm → m) and rotations of every frame.
    pub fn forward_kinematics(&self, scale: f32) -> Vec<WorldFrame> {
        (0..self.num_frames())
            .map(|f| {
                let vals = self.frame_values(f);
                let mut k = 0;
                let mut out = WorldFrame {
                    positions: Vec::with_capacity(self.joints.len()),
                    rotations: Vec::with_capacity(self.joints.len()),
                    root: None,
                };
                for j in &self.joints {
                    let mut t = Vec3::from(j.offset);
                    let mut r = Mat3::IDENTITY;
                    for c in &j.channels {
                        let v = vals[k];
                        k += 1;
                        match *c {
                            Channel::Position(a) => t[a] = v,
                            Channel::Rotation(a) => r *= axis_rotation(a, v.to_radians()),
                        }
                    }
                    let (p, g) = match j.parent {
                        Some(p) => (out.positions[p] + out.rotations[p] * (t * scale), out.rotations[p] * r),
                        None => (t * scale, r),
                    };
                    out.positions.push(p);
                    out.rotations.push(g);
                }
                out
            })
            .collect()
    }

    /// The file's text: the hierarchy, then one line of channel values per frame. Numbers are
    /// written in the shortest form that reads back to the same `f32`, so a round trip is exact.
    pub fn to_text(&self) -> String {
        let mut s = String::from("HIERARCHY\n");
        if !self.joints.is_empty() {
            self.write_joint(&mut s, 0, "ROOT", 0);
        }
        s += &format!("MOTION\nFrames: {}\nFrame Time: {}\n", self.num_frames(), self.frame_time);
        for f in 0..self.num_frames() {
            let line: Vec<String> = self.frame_values(f).iter().map(|v| v.to_string()).collect();
            s += &line.join(" ");
            s.push('\n');
        }
        s
    }

    fn write_joint(&self, s: &mut String, j: usize, keyword: &str, depth: usize) {
        let tab = "\t".repeat(depth);
        let joint = &self.joints[j];
        let [x, y, z] = joint.offset;
        *s += &format!("{tab}{keyword} {}\n{tab}{{\n{tab}\tOFFSET {x} {y} {z}\n", joint.name);
        let names: Vec<String> = joint.channels.iter().map(Channel::name).collect();
        *s += &format!("{tab}\tCHANNELS {} {}\n", names.len(), names.join(" "));
        for c in (j + 1..self.joints.len()).filter(|&c| self.joints[c].parent == Some(j)) {
            self.write_joint(s, c, "JOINT", depth + 1);
        }
        if let Some([x, y, z]) = joint.end_site {
            *s += &format!("{tab}\tEnd Site\n{tab}\t{{\n{tab}\t\tOFFSET {x} {y} {z}\n{tab}\t}}\n");
        }
        *s += &format!("{tab}}}\n");
    }

    /// The pose joints' world frames: forward kinematics, the joints before `rig.first` (a dummy
    /// root) left out, and with [`Rig::root_motion`] the root that dummy carries.
    pub fn world_frames(&self, rig: &Rig) -> Vec<WorldFrame> {
        let forward = Vec3::from(rig.forward);
        self.forward_kinematics(rig.scale)
            .into_iter()
            .map(|f| {
                let root = rig.root_motion.then(|| {
                    let d = rig.first - 1;
                    ground_root(f.positions[d], f.rotations[d], forward)
                });
                WorldFrame { positions: f.positions[rig.first..].to_vec(), rotations: f.rotations[rig.first..].to_vec(), root }
            })
            .collect()
    }

    /// Whether joint 0 is a root-motion joint in every frame: it has children, stays on the
    /// ground and turns about the vertical only (within a millimetre), and moves.
    pub fn carries_root_motion(&self, scale: f32) -> bool {
        const GROUND: f32 = 1e-3;
        let frames = self.forward_kinematics(scale);
        self.joints.len() > 1
            && !self.joint_is_static(0)
            && frames.iter().all(|f| f.positions[0].y.abs() <= GROUND && (f.rotations[0] * Vec3::Y - Vec3::Y).length() <= GROUND)
    }
}

/// How a dataset's joints sit in the BVH hierarchy they were imported from: what export needs to
/// write motion back in that hierarchy (offsets, channel order) and to turn the pose's two
/// orientation columns back into rotations. Dataset and model files carry it (`bvh_rig`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rig {
    /// The file's whole hierarchy, a dropped dummy root included (frame time and motion aside).
    pub joints: Vec<Joint>,
    /// Joints before this index (a dummy root that never moves) are not pose joints.
    pub first: usize,
    /// Metres per file unit.
    pub scale: f32,
    /// The pose joint whose ground projection is the root.
    pub root_joint: usize,
    /// The local axes every joint's orientation feature stores: forward (the root's facing) and up.
    pub forward: [f32; 3],
    pub up: [f32; 3],
    /// The dummy root (joint `first - 1`) carries the character's root, on the ground, as in
    /// exported files; `false`: it never moves and the root joint's ground projection is the root.
    #[serde(default)]
    pub root_motion: bool,
}

/// Why motion cannot be written in a rig.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RigError {
    #[error("joint `{0}` has rotation channels {1:?}: export needs none or three about distinct axes")]
    RotationChannels(String, Vec<String>),
    #[error("{got} joints in the frames, the rig has {expected} pose joints")]
    Joints { got: usize, expected: usize },
}

impl Rig {
    pub fn axes(&self) -> RootAxes {
        RootAxes { root_joint: self.root_joint, forward: self.forward.into(), up: self.up.into() }
    }

    pub fn pose_joints(&self) -> usize {
        self.joints.len() - self.first
    }

    /// Inverse kinematics of world frames (pose joints) into this rig's channels: each joint's
    /// local rotation `G_parent^T G` in its channel order, and its local translation in its
    /// position channels (an axis without one keeps the OFFSET). A frame's root goes into the
    /// dummy root joint (`first - 1`), so the file reads back with the same root whatever the
    /// pose's hips do; other dummy joints stay at their rest values, zero.
    pub fn to_bvh(&self, frames: &[WorldFrame], frame_time: f32) -> Result<Bvh, RigError> {
        let orders: Vec<Option<EulerRot>> = self.joints.iter().map(euler_order).collect::<Result<_, _>>()?;
        if let Some(f) = frames.iter().find(|f| f.positions.len() != self.pose_joints()) {
            return Err(RigError::Joints { got: f.positions.len(), expected: self.pose_joints() });
        }
        let num_channels = self.joints.iter().map(|j| j.channels.len()).sum();
        let rest = Bvh { joints: self.joints.clone(), frame_time, motion: vec![0.0; num_channels], num_channels };
        let rest = &rest.forward_kinematics(self.scale)[0];
        let mut motion = Vec::with_capacity(frames.len() * num_channels);
        for f in frames {
            let world = |k: usize| match f.root {
                Some((p, h)) if k + 1 == self.first => (p, Mat3::from_rotation_y(h)),
                _ if k < self.first => (rest.positions[k], rest.rotations[k]),
                _ => (f.positions[k - self.first], f.rotations[k - self.first]),
            };
            let carries = |k: usize| k >= self.first || (k + 1 == self.first && f.root.is_some());
            for (k, j) in self.joints.iter().enumerate() {
                let (p, g) = world(k);
                let (t, r) = match j.parent {
                    Some(parent) => {
                        let (pp, gp) = world(parent);
                        (gp.transpose() * (p - pp) / self.scale, gp.transpose() * g)
                    }
                    None => (p / self.scale, g),
                };
                let angles = match (carries(k), orders[k]) {
                    (true, Some(order)) => Quat::from_mat3(&r).normalize().to_euler(order),
                    _ => (0.0, 0.0, 0.0),
                };
                let mut rot = [angles.0, angles.1, angles.2].into_iter();
                for c in &j.channels {
                    motion.push(match (carries(k), *c) {
                        (false, _) => 0.0,
                        (true, Channel::Position(a)) => t[a],
                        (true, Channel::Rotation(_)) => rot.next().unwrap_or(0.0).to_degrees(),
                    });
                }
            }
        }
        Ok(Bvh { joints: self.joints.clone(), frame_time, motion, num_channels })
    }
}

/// Hips heights (metres) a readable file stands at in its first frame: outside them its units are
/// not the rig's.
const STANDING_HEIGHT: (f32, f32) = (0.3, 3.0);
/// Frame times a file may have (1000 to 1 frames per second), as the dataset's reader allows.
const FRAME_TIME: (f32, f32) = (1e-3, 1.0);

impl Rig {
    /// The pose joints' world frames of a file that may be on another skeleton, at `fps`: each pose
    /// joint found by name ([`find_joint`]: the same name, case, or a common alias), lengths in
    /// this rig's units, frames picked nearest in time when the file's rate differs. The root is
    /// the file's root motion joint if it has one, else the root joint's ground projection.
    /// Orientations are the file's joints' own, which on another skeleton's axes do not mean what
    /// the model's do: for playback, not for the model.
    pub fn pose_frames(&self, file: &Bvh, fps: f32) -> Result<Vec<WorldFrame>, String> {
        let names: Vec<&str> = file.joints.iter().map(|j| j.name.as_str()).collect();
        let pose_names = self.joints[self.first..].iter().map(|j| j.name.as_str());
        let found: Vec<(&str, Option<usize>)> = pose_names.map(|n| (n, find_joint(&names, n))).collect();
        let missing: Vec<&str> = found.iter().filter(|(_, i)| i.is_none()).map(|(n, _)| *n).collect();
        if !missing.is_empty() {
            return Err(format!(
                "the file has no joint for {} of the model's {} joints ({}); joints are matched by name, case or a common alias (docs/formats.md)",
                missing.len(),
                found.len(),
                missing.join(", ")
            ));
        }
        if !(FRAME_TIME.0..=FRAME_TIME.1).contains(&file.frame_time) {
            return Err(format!("a frame time of {} s is outside {} to {} s", file.frame_time, FRAME_TIME.0, FRAME_TIME.1));
        }
        let index: Vec<usize> = found.iter().filter_map(|(_, i)| *i).collect();
        let root_motion = !index.contains(&0) && file.carries_root_motion(self.scale);
        let forward = Vec3::from(self.forward);
        let all = file.forward_kinematics(self.scale);
        let hips = all[0].positions[index[self.root_joint]].y;
        if !(STANDING_HEIGHT.0..=STANDING_HEIGHT.1).contains(&hips) {
            return Err(format!(
                "its root joint stands {hips:.2} m high in the first frame, taking its lengths in {} m units as the model's data: a file in other units cannot be played",
                self.scale
            ));
        }
        let frames = ((all.len() - 1) as f32 * file.frame_time * fps).floor() as usize + 1;
        Ok((0..frames)
            .map(|k| {
                let f = &all[((k as f32 / fps / file.frame_time).round() as usize).min(all.len() - 1)];
                WorldFrame {
                    positions: index.iter().map(|&i| f.positions[i]).collect(),
                    rotations: index.iter().map(|&i| f.rotations[i]).collect(),
                    root: root_motion.then(|| ground_root(f.positions[0], f.rotations[0], forward)),
                }
            })
            .collect())
    }
}

/// The Euler order of a joint's rotation channels as written (`Zrotation Xrotation Yrotation` is
/// the intrinsic ZXY, `Rz · Rx · Ry`), or `None` if it has no rotation channels.
fn euler_order(j: &Joint) -> Result<Option<EulerRot>, RigError> {
    let axes: Vec<usize> = j.channels.iter().filter_map(|c| if let Channel::Rotation(a) = c { Some(*a) } else { None }).collect();
    let order = match axes[..] {
        [] => return Ok(None),
        [0, 1, 2] => EulerRot::XYZ,
        [0, 2, 1] => EulerRot::XZY,
        [1, 0, 2] => EulerRot::YXZ,
        [1, 2, 0] => EulerRot::YZX,
        [2, 0, 1] => EulerRot::ZXY,
        [2, 1, 0] => EulerRot::ZYX,
        _ => {
            let names = j.channels.iter().filter(|c| matches!(c, Channel::Rotation(_))).map(Channel::name).collect();
            return Err(RigError::RotationChannels(j.name.clone(), names));
        }
    };
    Ok(Some(order))
}

fn axis_rotation(axis: usize, a: f32) -> Mat3 {
    match axis {
        0 => Mat3::from_rotation_x(a),
        1 => Mat3::from_rotation_y(a),
        _ => Mat3::from_rotation_z(a),
    }
}

fn parse_joint(tk: &mut Tokens, joints: &mut Vec<Joint>, parent: Option<usize>, line: usize, depth: usize) -> Result<(), BvhError> {
    if depth > MAX_DEPTH {
        return Err(tk.err(line, format!("joints nested more than {MAX_DEPTH} deep")));
    }
    let (_, name) = tk.next("joint name")?;
    tk.expect("{")?;
    tk.expect("OFFSET")?;
    let offset = [tk.number("OFFSET x")?, tk.number("OFFSET y")?, tk.number("OFFSET z")?];
    let me = joints.len();
    joints.push(Joint { name: name.to_string(), parent, offset, channels: Vec::new(), end_site: None, line });
    loop {
        let (l, t) = tk.next("`CHANNELS`, `JOINT`, `End Site` or `}`")?;
        match t.to_ascii_uppercase().as_str() {
            "CHANNELS" => {
                let (cl, n) = tk.next("channel count")?;
                let n: usize = n.parse().map_err(|_| tk.err(cl, format!("expected a channel count, found `{n}`")))?;
                for _ in 0..n {
                    let (cl, c) = tk.next("channel name")?;
                    let ch = Channel::parse(c).ok_or_else(|| tk.err(cl, format!("unknown channel `{c}`")))?;
                    joints[me].channels.push(ch);
                }
            }
            "JOINT" => parse_joint(tk, joints, Some(me), l, depth + 1)?,
            "END" => {
                tk.expect("Site")?;
                tk.expect("{")?;
                tk.expect("OFFSET")?;
                let mut end = [0.0; 3];
                for (e, a) in end.iter_mut().zip(["x", "y", "z"]) {
                    *e = tk.number(&format!("End Site OFFSET {a}"))?;
                }
                joints[me].end_site.get_or_insert(end);
                tk.expect("}")?;
            }
            "}" => return Ok(()),
            _ => return Err(tk.err(l, format!("unexpected `{t}` in joint `{name}`"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A two-joint rig: a dummy root (6 channels) and a joint with the given rotation order.
    fn rig(order: [usize; 3]) -> Rig {
        let channels = |o: [usize; 3]| {
            let mut c: Vec<Channel> = (0..3).map(Channel::Position).collect();
            c.extend(o.map(Channel::Rotation));
            c
        };
        let joint =
            |name: &str, parent, offset| Joint { name: name.into(), parent, offset, channels: channels(order), end_site: None, line: 0 };
        Rig {
            joints: vec![
                joint("root", None, [0.0; 3]),
                joint("hips", Some(0), [0.0, 90.0, 0.0]),
                joint("leg", Some(1), [10.0, -40.0, 0.0]),
            ],
            first: 1,
            scale: 0.01,
            root_joint: 0,
            forward: [0.0, 0.0, 1.0],
            up: [1.0, 0.0, 0.0],
            root_motion: true,
        }
    }

    #[test]
    fn every_rotation_order_writes_back_the_world_frames() {
        let g1 = Mat3::from_euler(EulerRot::XYZ, 0.3, -1.1, 2.0);
        let g2 = g1 * Mat3::from_euler(EulerRot::YZX, -0.7, 0.4, 1.3);
        let frame = WorldFrame {
            positions: vec![Vec3::new(1.0, 0.9, -2.0), Vec3::new(1.2, 0.5, -2.1)],
            rotations: vec![g1, g2],
            root: Some((Vec3::new(1.0, 0.0, -2.0), 2.5)),
        };
        for order in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
            let rig = rig(order);
            let bvh = rig.to_bvh(std::slice::from_ref(&frame), 1.0 / 30.0).unwrap();
            let back = Bvh::parse(&bvh.to_text(), "t.bvh").unwrap().world_frames(&rig);
            for j in 0..2 {
                assert!((back[0].positions[j] - frame.positions[j]).length() < 1e-5, "{order:?}");
                assert!(back[0].rotations[j].abs_diff_eq(frame.rotations[j], 1e-5), "{order:?} joint {j}");
            }
            let (p, h) = back[0].root.unwrap();
            assert!((p - Vec3::new(1.0, 0.0, -2.0)).length() < 1e-5 && (h - 2.5).abs() < 1e-5, "{order:?}: the root");
        }
    }

    #[test]
    fn root_motion_is_a_moving_joint_on_the_ground_turning_about_up() {
        let rig = rig([2, 0, 1]);
        let frame = |root: Vec3| WorldFrame {
            positions: vec![root + Vec3::Y, root + Vec3::new(0.1, 0.5, 0.0)],
            rotations: vec![Mat3::IDENTITY; 2],
            root: Some((root, 0.0)),
        };
        let write = |frames: &[WorldFrame], tilt: Mat3| {
            let mut b = rig.to_bvh(frames, 1.0 / 30.0).unwrap();
            // Tilt the root joint by rewriting its rotation channels (Z X Y) in every frame.
            let (z, x, y) = Quat::from_mat3(&tilt).to_euler(EulerRot::ZXY);
            for f in 0..b.num_frames() {
                let at = f * b.num_channels + 3;
                b.motion[at..at + 3].copy_from_slice(&[z.to_degrees(), x.to_degrees(), y.to_degrees()]);
            }
            b
        };
        let walk: Vec<WorldFrame> = (0..3).map(|t| frame(Vec3::new(0.1 * t as f32, 0.0, 0.0))).collect();
        assert!(write(&walk, Mat3::from_rotation_y(0.5)).carries_root_motion(0.01));
        assert!(!write(&walk, Mat3::from_rotation_x(0.1)).carries_root_motion(0.01), "tilted: not a ground root");
        let still: Vec<WorldFrame> = (0..3).map(|_| frame(Vec3::ZERO)).collect();
        assert!(!write(&still, Mat3::IDENTITY).carries_root_motion(0.01), "a root that never moves is a static dummy");
    }

    #[test]
    fn unsupported_rotation_channels_are_an_error_naming_the_joint() {
        let mut rig = rig([2, 0, 1]);
        rig.joints[2].channels = vec![Channel::Rotation(2), Channel::Rotation(2)];
        let e = rig.to_bvh(&[], 1.0 / 30.0).unwrap_err().to_string();
        assert!(e.contains("`leg`") && e.contains("Zrotation"), "{e}");
    }

    #[test]
    fn channels_are_stored_by_their_file_names() {
        let json = serde_json::to_string(&vec![Channel::Position(0), Channel::Rotation(2)]).unwrap();
        assert_eq!(json, r#"["Xposition","Zrotation"]"#);
        assert_eq!(serde_json::from_str::<Vec<Channel>>(&json).unwrap(), vec![Channel::Position(0), Channel::Rotation(2)]);
    }
}
