//! BVH motion capture: parser and forward kinematics.
//!
//! Handles any hierarchy, any channel order and any rotation order: a joint's local rotation is the
//! product of its rotation channels in the order written (`Zrotation Xrotation Yrotation` gives
//! `Rz · Rx · Ry`), acting on column vectors. Every error names the file and line.

use glam::{Mat3, Vec3};
use mvae::pose::WorldFrame;
use std::fmt;
use std::path::Path;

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

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    Position(usize),
    Rotation(usize),
}

impl Channel {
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

#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub name: String,
    pub parent: Option<usize>,
    pub offset: Vec3,
    pub channels: Vec<Channel>,
    /// Line of the joint's declaration, for error messages.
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
    pub fn load(path: &Path) -> Result<Self, BvhError> {
        let err = |msg: String| BvhError { file: path.display().to_string(), line: 0, msg };
        // A FIFO or a device would block the read or never end.
        if !path.is_file() {
            return Err(err("not a regular file".into()));
        }
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        Self::parse(&text, &path.display().to_string())
    }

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
                let mut out =
                    WorldFrame { positions: Vec::with_capacity(self.joints.len()), rotations: Vec::with_capacity(self.joints.len()) };
                for j in &self.joints {
                    let mut t = j.offset;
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
    let offset = Vec3::new(tk.number("OFFSET x")?, tk.number("OFFSET y")?, tk.number("OFFSET z")?);
    let me = joints.len();
    joints.push(Joint { name: name.to_string(), parent, offset, channels: Vec::new(), line });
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
                for a in ["x", "y", "z"] {
                    tk.number(&format!("End Site OFFSET {a}"))?;
                }
                tk.expect("}")?;
            }
            "}" => return Ok(()),
            _ => return Err(tk.err(l, format!("unexpected `{t}` in joint `{name}`"))),
        }
    }
}
