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

#[derive(Clone, Debug)]
pub struct Dataset {
    pub layout: PoseLayout,
    pub skeleton: Skeleton,
    /// `[num_frames, layout.dim()]`, row major.
    pub frames: Vec<f32>,
    pub clips: Vec<Clip>,
    pub norm: Normalisation,
    pub fps: f32,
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
        Self { layout, skeleton, frames, clips: out, norm, fps }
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
        let d = Self { layout, skeleton, frames: frames.data.clone(), clips, norm: Normalisation::read(&f, d)?, fps };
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
        debug_assert_eq!(out.frames.len() % d, 0);
        out
    }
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
    fn normalisation_floors_constant_features() {
        let n = Normalisation::from_frames(&[1.0, 5.0, 3.0, 5.0], 2);
        assert_eq!(n.mean, vec![2.0, 5.0]);
        assert_eq!(n.std, vec![1.0, 1.0]);
        let mut x = vec![3.0, 5.0];
        n.normalise(&mut x);
        assert_eq!(x, vec![1.0, 0.0]);
    }
}
