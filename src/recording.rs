//! A character's motion as it was generated, kept to be written out as BVH: the trainer's
//! `generate` records whole takes, the page's cells their last seconds.
//!
//! Each frame is the pose (feature units) with the root it is expressed in, the root after
//! integrating that pose's velocity ([`crate::character::Root::integrate`]), so the first frame
//! is the start pose where the character was placed.

use crate::bvh::{Rig, RigError};
use crate::character::Root;
use crate::pose::{world_frame, PoseLayout, WorldFrame};
use glam::Vec3;
use std::collections::VecDeque;

#[derive(Clone, Debug)]
pub struct Recording {
    frames: VecDeque<(Root, Vec<f32>)>,
    /// The most frames kept: older ones are dropped first.
    capacity: usize,
}

impl Recording {
    pub fn new(capacity: usize) -> Self {
        Self { frames: VecDeque::new(), capacity: capacity.max(1) }
    }

    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    pub fn clear(&mut self) {
        self.frames.clear();
    }

    pub fn push(&mut self, root: Root, pose: &[f32]) {
        if self.frames.len() == self.capacity {
            self.frames.pop_front();
        }
        self.frames.push_back((root, pose.to_vec()));
    }

    /// The poses kept, oldest first.
    pub fn poses(&self) -> impl Iterator<Item = &[f32]> {
        self.frames.iter().map(|(_, p)| p.as_slice())
    }

    /// The world frames of the last `frames` frames (all, if fewer are kept).
    pub fn world_frames(&self, layout: &PoseLayout, rig: &Rig, frames: usize) -> Vec<WorldFrame> {
        let axes = rig.axes();
        let skip = self.frames.len().saturating_sub(frames);
        self.frames
            .iter()
            .skip(skip)
            .map(|(root, pose)| world_frame(layout, &axes, pose, Vec3::new(root.position.x, 0.0, root.position.y), root.heading))
            .collect()
    }

    /// The last `frames` frames as a BVH file in `rig`'s hierarchy, at `fps`.
    pub fn to_bvh_text(&self, layout: &PoseLayout, rig: &Rig, fps: f32, frames: usize) -> Result<String, RigError> {
        Ok(rig.to_bvh(&self.world_frames(layout, rig, frames), 1.0 / fps)?.to_text())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    #[test]
    fn keeps_the_last_frames_up_to_its_capacity() {
        let mut r = Recording::new(3);
        for k in 0..5 {
            r.push(Root::new(Vec2::ZERO, 0.0), &[k as f32]);
        }
        assert_eq!(r.poses().map(|p| p[0]).collect::<Vec<_>>(), vec![2.0, 3.0, 4.0]);
    }
}
