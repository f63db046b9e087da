//! The pose dataset file written by `trainer import` (format in `docs/formats.md`).
//!
//! Frames of all clips are stored back to back; clip ranges keep training rollouts inside a clip.

use crate::pose::PoseLayout;
use crate::skeleton::Skeleton;
use crate::tensor_file::{FileError, Result, TensorFile, TensorFileWriter};
use serde::{Deserialize, Serialize};

pub const FORMAT: &str = "mvae-dataset/1";

/// Features whose standard deviation is below this are treated as constant (divide by 1 instead).
pub const STD_FLOOR: f32 = 1e-4;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clip {
    pub name: String,
    /// Frame range `[start, end)` in the dataset's frames.
    #[serde(skip)]
    pub start: usize,
    #[serde(skip)]
    pub end: usize,
    pub content: Option<String>,
    pub style: Option<String>,
    /// True for the left/right mirrored copy of a source clip.
    pub mirrored: bool,
    /// For a synthesised clip (`trainer import --transitions`): the clips it was made from.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sources: Vec<String>,
    /// Frames cut off the end of the captured clip (`trainer import --transitions` cuts the
    /// decelerating tails of runs).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub trimmed: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl Clip {
    pub fn len(&self) -> usize {
        self.end - self.start
    }

    pub fn is_empty(&self) -> bool {
        self.end == self.start
    }

    /// Made by the import, not captured: measures of the mocap leave it out.
    pub fn is_synthetic(&self) -> bool {
        !self.sources.is_empty()
    }

    /// A start frame a third of the way in: past the clip's first steps, mid-motion.
    pub fn mid_motion(&self) -> usize {
        self.start + self.len() / 3
    }
}

/// Per-feature z-score statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct Normalisation {
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
}

impl Normalisation {
    /// Mean and standard deviation over rows of `frames` (`dim` wide), with [`STD_FLOOR`].
    pub fn from_frames(frames: &[f32], dim: usize) -> Self {
        let n = (frames.len() / dim).max(1) as f64;
        let mut sum = vec![0f64; dim];
        let mut sq = vec![0f64; dim];
        for row in frames.chunks_exact(dim) {
            for (k, v) in row.iter().enumerate() {
                sum[k] += *v as f64;
                sq[k] += (*v as f64) * (*v as f64);
            }
        }
        let mean: Vec<f32> = sum.iter().map(|s| (s / n) as f32).collect();
        let std = (0..dim)
            .map(|k| {
                let var = (sq[k] / n - (sum[k] / n).powi(2)).max(0.0);
                let s = var.sqrt() as f32;
                if s < STD_FLOOR {
                    1.0
                } else {
                    s
                }
            })
            .collect();
        Self { mean, std }
    }

    pub fn normalise(&self, x: &mut [f32]) {
        let d = self.mean.len();
        for (k, v) in x.iter_mut().enumerate() {
            *v = (*v - self.mean[k % d]) / self.std[k % d];
        }
    }

    pub fn denormalise(&self, x: &mut [f32]) {
        self.denormalise_leading(x, self.mean.len());
    }

    /// Denormalise rows that hold only the first `width` features.
    pub fn denormalise_leading(&self, x: &mut [f32], width: usize) {
        for (k, v) in x.iter_mut().enumerate() {
            *v = *v * self.std[k % width] + self.mean[k % width];
        }
    }

    pub fn write(&self, w: &mut TensorFileWriter) {
        w.f32("mean", &[self.mean.len()], &self.mean).f32("std", &[self.std.len()], &self.std);
    }

    pub fn read(f: &TensorFile, dim: usize) -> Result<Self> {
        let mean = f.f32_shaped("mean", &[dim])?.data.clone();
        let std = f.f32_shaped("std", &[dim])?.data.clone();
        if std.iter().any(|s| !s.is_finite() || *s <= 0.0) {
            return Err(FileError::Invalid("std must be positive".into()));
        }
        Ok(Self { mean, std })
    }
}

/// The motion type of every frame (paper, "Acyclic Motions": the type one-hot joins the MVAE's
/// condition). Empty for a dataset without types; otherwise `of_frame[i]` indexes `names`, and
/// `names[0]` is the type a character is in unless an action is forced (locomotion).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MotionTypes {
    pub names: Vec<String>,
    pub of_frame: Vec<u8>,
}

/// The most motion types a dataset may name (a one-hot of more would be no small condition).
pub const MAX_MOTION_TYPES: usize = 64;

impl MotionTypes {
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Frames of each type, in the order of `names`.
    pub fn frames_by_type(&self) -> Vec<usize> {
        let mut n = vec![0; self.names.len()];
        self.of_frame.iter().for_each(|&t| n[t as usize] += 1);
        n
    }

    /// An error unless the names are distinct, non-empty and at most [`MAX_MOTION_TYPES`], and
    /// every one of `frames` frames has a type among them.
    pub fn check(&self, frames: usize) -> std::result::Result<(), String> {
        if self.is_empty() {
            return if self.of_frame.is_empty() { Ok(()) } else { Err("frame types without type names".into()) };
        }
        if self.names.len() > MAX_MOTION_TYPES {
            return Err(format!("{} motion types, at most {MAX_MOTION_TYPES}", self.names.len()));
        }
        let mut seen = std::collections::HashSet::new();
        if let Some(bad) = self.names.iter().find(|n| n.is_empty() || !seen.insert(n.as_str())) {
            return Err(format!("motion type `{bad}` is empty or named twice"));
        }
        if self.of_frame.len() != frames {
            return Err(format!("{} frame types for {frames} frames", self.of_frame.len()));
        }
        match self.of_frame.iter().position(|&t| t as usize >= self.names.len()) {
            Some(i) => Err(format!("frame {i} has motion type {}, but only {} are named", self.of_frame[i], self.names.len())),
            None => Ok(()),
        }
    }
}

#[derive(Clone, Debug)]
pub struct Dataset {
    pub layout: PoseLayout,
    pub skeleton: Skeleton,
    /// `[num_frames, layout.dim()]`, row major.
    pub frames: Vec<f32>,
    pub clips: Vec<Clip>,
    pub norm: Normalisation,
    pub fps: f32,
    pub motion_types: MotionTypes,
}

/// The largest size a pose feature may have (metres, metres or radians per frame, orientation axis
/// components): a root that moves a kilometre in a frame, or a joint a kilometre from it, is no motion.
pub const MAX_FEATURE: f32 = 1e3;
/// The frame rates a dataset may have (frames per second).
pub const FPS_RANGE: (f32, f32) = (1.0, 1000.0);

impl Dataset {
    /// Assemble from clips of feature rows; computes the normalisation.
    pub fn new(layout: PoseLayout, skeleton: Skeleton, clips: Vec<(Clip, Vec<Vec<f32>>)>, fps: f32) -> Self {
        let mut frames = Vec::new();
        let mut out = Vec::new();
        for (mut clip, rows) in clips {
            clip.start = frames.len() / layout.dim();
            for r in &rows {
                assert_eq!(r.len(), layout.dim());
                frames.extend_from_slice(r);
            }
            clip.end = frames.len() / layout.dim();
            out.push(clip);
        }
        let norm = Normalisation::from_frames(&frames, layout.dim());
        Self { layout, skeleton, frames, clips: out, norm, fps, motion_types: MotionTypes::default() }
    }

    /// The same frames with a motion type per clip (an index into `names`, one per clip).
    pub fn with_clip_types(self, names: Vec<String>, of_clip: &[u8]) -> Self {
        assert_eq!(of_clip.len(), self.clips.len(), "one type per clip");
        let of_frame = self.clips.iter().zip(of_clip).flat_map(|(c, &t)| std::iter::repeat_n(t, c.len())).collect();
        self.with_frame_types(names, of_frame)
    }

    /// The same frames with a motion type per frame (an index into `names`).
    pub fn with_frame_types(mut self, names: Vec<String>, of_frame: Vec<u8>) -> Self {
        assert_eq!(of_frame.len(), self.num_frames(), "one type per frame");
        self.motion_types = MotionTypes { names, of_frame };
        self
    }

    pub fn num_frames(&self) -> usize {
        self.frames.len() / self.layout.dim()
    }

    pub fn frame(&self, i: usize) -> &[f32] {
        let d = self.layout.dim();
        &self.frames[i * d..(i + 1) * d]
    }

    /// Frames `i` of the clips `keep` accepts that can start a rollout of `steps` predictions
    /// without leaving their clip.
    pub fn rollout_starts(&self, steps: usize, keep: impl Fn(&Clip) -> bool) -> Vec<usize> {
        self.clips.iter().filter(|c| keep(c)).flat_map(|c| c.start..c.end.saturating_sub(steps).max(c.start)).collect()
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = TensorFileWriter::default();
        let d = self.layout.dim();
        w.meta("format", FORMAT)
            .meta("fps", self.fps.to_string())
            .meta("units", "metres and radians; velocities per frame; root space: +Z forward, +X left, +Y up");
        w.f32("frames", &[self.num_frames(), d], &self.frames);
        let ranges: Vec<i64> = self.clips.iter().flat_map(|c| [c.start as i64, c.end as i64]).collect();
        w.i64("clip_ranges", &[self.clips.len(), 2], &ranges);
        w.meta_json("clips", &self.clips);
        self.layout.write(&mut w);
        self.norm.write(&mut w);
        self.skeleton.write(&mut w);
        if !self.motion_types.is_empty() {
            let types: Vec<i64> = self.motion_types.of_frame.iter().map(|&t| t as i64).collect();
            w.meta_json("motion_types", &self.motion_types.names).i64("motion_type", &[types.len()], &types);
        }
        w.to_bytes()
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let f = TensorFile::from_bytes(bytes)?;
        let format = f.meta("format")?;
        if format != FORMAT {
            return Err(FileError::BadMeta { key: "format".into(), msg: format!("`{format}`, expected `{FORMAT}`") });
        }
        let layout = PoseLayout::read(&f)?;
        let d = layout.dim();
        let frames = f.f32("frames")?;
        if frames.shape.len() != 2 || frames.shape[1] != d {
            return Err(FileError::Shape { name: "frames".into(), got: frames.shape.clone(), expected: vec![0, d] });
        }
        let n = frames.shape[0];
        let mut clips: Vec<Clip> = f.meta_json("clips")?;
        let ranges = f.i64("clip_ranges")?;
        if ranges.shape != [clips.len(), 2] {
            return Err(FileError::Shape { name: "clip_ranges".into(), got: ranges.shape.clone(), expected: vec![clips.len(), 2] });
        }
        if clips.is_empty() {
            return Err(FileError::Invalid("the dataset holds no clips".into()));
        }
        for (c, r) in clips.iter_mut().zip(ranges.data.chunks_exact(2)) {
            if r[0] < 0 || r[0] > r[1] || r[1] as usize > n {
                return Err(FileError::Invalid(format!("clip `{}` has range {r:?} outside {n} frames", c.name)));
            }
            // Every reader may take a clip's first and last frame.
            if r[0] == r[1] {
                return Err(FileError::Invalid(format!("clip `{}` has no frames", c.name)));
            }
            c.start = r[0] as usize;
            c.end = r[1] as usize;
        }
        let skeleton = Skeleton::read(&f)?;
        if skeleton.len() != layout.joints {
            return Err(FileError::Invalid(format!("{} joints in skeleton, {} in layout", skeleton.len(), layout.joints)));
        }
        let fps = f.meta("fps")?.parse().map_err(|_| FileError::BadMeta { key: "fps".into(), msg: "not a number".into() })?;
        let motion_types = read_motion_types(&f)?;
        motion_types.check(n).map_err(|msg| FileError::BadMeta { key: "motion_types".into(), msg })?;
        let d = Self { layout, skeleton, frames: frames.data.clone(), clips, norm: Normalisation::read(&f, d)?, fps, motion_types };
        d.check_values()?;
        Ok(d)
    }

    /// An error unless the frame rate is within [`FPS_RANGE`] and every feature is finite and at
    /// most [`MAX_FEATURE`] in size, naming the clip and frame of the first that is not. The
    /// importer checks what it is about to write with the same, so that it never writes a file
    /// this reader refuses.
    pub fn check_values(&self) -> Result<()> {
        if !(FPS_RANGE.0..=FPS_RANGE.1).contains(&self.fps) {
            return Err(FileError::BadMeta {
                key: "fps".into(),
                msg: format!("{} is not within {}..={} frames per second", self.fps, FPS_RANGE.0, FPS_RANGE.1),
            });
        }
        let f = self.layout.dim();
        let Some(i) = self.frames.iter().position(|v| !v.is_finite() || v.abs() > MAX_FEATURE) else { return Ok(()) };
        let frame = i / f;
        let clip = self.clips.iter().find(|c| (c.start..c.end).contains(&frame));
        let name = clip.map_or("(no clip)", |c| c.name.as_str());
        Err(FileError::Invalid(format!(
            "clip `{name}` frame {}: feature {} is {}, not a finite number of at most {MAX_FEATURE} (a joint or a root step beyond a kilometre)",
            frame - clip.map_or(0, |c| c.start),
            i % f,
            self.frames[i]
        )))
    }

    pub fn load(path: &std::path::Path) -> std::result::Result<Self, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Self::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The motion type of frame `i` (0, the first type, in a dataset without types).
    pub fn motion_type(&self, i: usize) -> usize {
        self.motion_types.of_frame.get(i).map_or(0, |&t| t as usize)
    }

    /// A smaller dataset holding only the given clips (e.g. start poses for the page).
    pub fn subset(&self, clip_indices: &[usize]) -> Self {
        let d = self.layout.dim();
        let clips = clip_indices
            .iter()
            .map(|&i| {
                let c = &self.clips[i];
                let rows = (c.start..c.end).map(|k| self.frame(k).to_vec()).collect();
                (c.clone(), rows)
            })
            .collect();
        let mut out = Self::new(self.layout, self.skeleton.clone(), clips, self.fps);
        out.norm = self.norm.clone(); // keep the training statistics
        if !self.motion_types.is_empty() {
            let t = &self.motion_types;
            let of_frame = clip_indices.iter().flat_map(|&i| t.of_frame[self.clips[i].start..self.clips[i].end].iter().copied()).collect();
            out.motion_types = MotionTypes { names: t.names.clone(), of_frame };
        }
        debug_assert_eq!(out.frames.len() % d, 0);
        out
    }
}

/// The types of a file that has them (`motion_types` names, `motion_type` per frame); none otherwise.
fn read_motion_types(f: &TensorFile) -> Result<MotionTypes> {
    if f.meta("motion_types").is_err() && f.i64("motion_type").is_err() {
        return Ok(MotionTypes::default());
    }
    let names: Vec<String> = f.meta_json("motion_types")?;
    let types = f.i64("motion_type")?;
    let of_frame = types
        .data
        .iter()
        .map(|&t| u8::try_from(t).map_err(|_| FileError::Invalid(format!("motion type {t} is not a type index"))))
        .collect::<Result<_>>()?;
    Ok(MotionTypes { names, of_frame })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Dataset {
        let layout = PoseLayout::new(1);
        let skeleton = Skeleton { names: vec!["Hips".into()], parents: vec![-1], bone_lengths: vec![0.0], rig: None };
        let clip = |name: &str| Clip {
            name: name.into(),
            start: 0,
            end: 0,
            content: None,
            style: None,
            mirrored: false,
            sources: vec![],
            trimmed: 0,
        };
        let rows = |n: usize, v: f32| (0..n).map(|i| vec![v + i as f32; layout.dim()]).collect();
        Dataset::new(layout, skeleton, vec![(clip("a"), rows(5, 0.0)), (clip("b"), rows(3, 10.0))], 30.0)
    }

    #[test]
    fn round_trip_and_rollout_starts_stay_in_clip() {
        let d = tiny();
        let back = Dataset::from_bytes(&d.to_bytes()).unwrap();
        assert_eq!(back.frames, d.frames);
        assert_eq!(back.clips, d.clips);
        assert_eq!((back.clips[1].start, back.clips[1].end), (5, 8));
        // Two steps from frame i need frames i+1, i+2 in the same clip.
        assert_eq!(d.rollout_starts(2, |_| true), vec![0, 1, 2, 5]);
        assert_eq!(d.rollout_starts(2, |c| c.start > 0), vec![5]);
    }

    #[test]
    fn empty_clips_no_clips_and_bad_fps_are_errors() {
        let d = tiny();
        let mut empty = d.clone();
        empty.clips[1].end = empty.clips[1].start;
        empty.clips.truncate(2);
        let e = Dataset::from_bytes(&empty.to_bytes()).expect_err("an empty clip");
        assert!(e.to_string().contains("clip `b` has no frames"), "{e}");
        let mut none = d.clone();
        none.clips.clear();
        assert!(Dataset::from_bytes(&none.to_bytes()).expect_err("no clips").to_string().contains("no clips"));
        for fps in [0.0, -30.0, f32::INFINITY, 1e38, 1e-30] {
            let bad = Dataset { fps, ..d.clone() };
            assert!(Dataset::from_bytes(&bad.to_bytes()).is_err(), "fps {fps}");
        }
        // Extreme but finite values (a teleport, a root 3e38 m away) are refused, naming where.
        for v in [3e38, -2e3] {
            let mut bad = d.clone();
            let at = bad.clips[1].start * bad.layout.dim() + bad.layout.dim() + 4;
            bad.frames[at] = v;
            let e = Dataset::from_bytes(&bad.to_bytes()).expect_err("an extreme value").to_string();
            assert!(e.contains("clip `b` frame 1: feature 4"), "{e}");
        }
    }

    #[test]
    fn motion_types_round_trip_follow_subsets_and_bad_ones_are_refused() {
        let names = vec!["locomotion".to_string(), "raise-left".to_string()];
        let d = tiny().with_clip_types(names.clone(), &[1, 0]);
        assert_eq!(d.motion_types.of_frame, vec![1, 1, 1, 1, 1, 0, 0, 0]);
        assert_eq!(d.motion_types.frames_by_type(), vec![3, 5]);
        let back = Dataset::from_bytes(&d.to_bytes()).unwrap();
        assert_eq!(back.motion_types, d.motion_types);
        assert_eq!((back.motion_type(4), back.motion_type(5)), (1, 0));
        let sub = d.subset(&[1, 0]);
        assert_eq!(sub.motion_types.of_frame, vec![0, 0, 0, 1, 1, 1, 1, 1]);
        // A dataset without types reads as the first type everywhere and writes no type tensors.
        let plain = Dataset::from_bytes(&tiny().to_bytes()).unwrap();
        assert!(plain.motion_types.is_empty() && plain.motion_type(3) == 0);
        for (bad, want) in [
            (MotionTypes { names: names.clone(), of_frame: vec![2; 8] }, "frame 0 has motion type 2"),
            (MotionTypes { names: names.clone(), of_frame: vec![0; 7] }, "7 frame types for 8 frames"),
            (MotionTypes { names: vec!["a".into(), "a".into()], of_frame: vec![0; 8] }, "named twice"),
        ] {
            let e = Dataset::from_bytes(&Dataset { motion_types: bad, ..d.clone() }.to_bytes()).expect_err(want).to_string();
            assert!(e.contains(want), "{e}");
        }
    }

    #[test]
    fn normalisation_floors_constant_features() {
        let n = Normalisation::from_frames(&[1.0, 5.0, 3.0, 5.0], 2);
        assert_eq!(n.mean, vec![2.0, 5.0]);
        assert_eq!(n.std, vec![1.0, 1.0]);
        let mut x = vec![3.0, 5.0];
        n.normalise(&mut x);
        assert_eq!(x, vec![1.0, 0.0]);
    }
}
