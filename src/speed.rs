//! Root speeds and their distribution: whether a model's motion keeps the data's gaits (the
//! mocap's walks at 1–1.5 m/s, its runs at 2.5–3 m/s). The trainer's evaluation and the page's
//! random-walk cell bin speeds the same way.

use crate::pose::PoseLayout;
use glam::Vec2;

/// Root speed above which a frame counts as running (the data's walks stay below it), m/s.
pub const RUNNING_SPEED: f32 = 2.0;
/// Width of a histogram bin, m/s.
pub const BIN: f32 = 0.25;
/// The last bin starts here (m/s): faster frames count in it.
pub const TOP: f32 = 4.0;
/// Bins from 0 to [`TOP`], the last open-ended.
pub const BINS: usize = (TOP / BIN) as usize + 1;

/// The planar root speed of a pose (feature units) at `fps` frames per second, m/s.
pub fn root_speed(pose: &[f32], fps: f32) -> f32 {
    let v = &pose[PoseLayout::ROOT_VELOCITY];
    Vec2::new(v[0], v[1]).length() * fps
}

/// Counts of speeds per [`BIN`]; non-finite speeds are left out.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpeedHistogram {
    counts: Vec<u64>,
}

impl SpeedHistogram {
    pub fn of(speeds: impl IntoIterator<Item = f32>) -> Self {
        let mut h = Self::default();
        speeds.into_iter().for_each(|v| h.add(v));
        h
    }

    pub fn add(&mut self, v: f32) {
        if v.is_finite() {
            self.counts.resize(BINS, 0);
            self.counts[((v.max(0.0) / BIN) as usize).min(BINS - 1)] += 1;
        }
    }

    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The fraction of speeds in each bin ([`BINS`] numbers; zeros when empty).
    pub fn fractions(&self) -> Vec<f64> {
        let n = self.total().max(1) as f64;
        (0..BINS).map(|k| self.counts.get(k).copied().unwrap_or(0) as f64 / n).collect()
    }

    /// The fraction faster than [`RUNNING_SPEED`] (a bin boundary).
    pub fn running_fraction(&self) -> f64 {
        let from = (RUNNING_SPEED / BIN) as usize;
        self.fractions()[from..].iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fractions_the_open_last_bin_and_running() {
        let h = SpeedHistogram::of([0.1, 0.2, 1.1, 9.0, f32::NAN]);
        let f = h.fractions();
        assert_eq!((f.len(), h.total()), (17, 4));
        assert_eq!((f[0], f[4], f[16]), (0.5, 0.25, 0.25));
        assert_eq!(SpeedHistogram::of([1.0, 2.5, 3.0, 1.9]).running_fraction(), 0.5);
        assert_eq!(SpeedHistogram::default().fractions(), vec![0.0; BINS]);
        let mut pose = vec![0.0; 5];
        pose[..2].copy_from_slice(&[0.03, 0.04]);
        assert!((root_speed(&pose, 30.0) - 1.5).abs() < 1e-6);
    }
}
