//! A character's motion as it was generated, kept to be written out as BVH: the trainer's
//! `generate` records whole takes, the page's cells their last seconds.
//!
//! Each frame is the pose (feature units) with the root it is expressed in, the root after
//! integrating that pose's velocity ([`crate::character::Root::integrate`]), so the first frame
//! is the start pose where the character was placed.

use crate::bvh::{Rig, RigError};
use crate::character::Root;
use crate::pose::{world_frame, PoseLayout, WorldFrame};
use glam::{Vec2, Vec3};

#[derive(Clone, Debug)]
pub struct Recording {
    /// Each frame's root (x, z, heading) then its pose, in a ring allocated whole at the start, so
    /// that a page recording all the time does not grow.
    data: Vec<f32>,
    dim: usize,
    /// The most frames kept: older ones are overwritten first.
    capacity: usize,
    first: usize,
    len: usize,
}

impl Recording {
    /// Room for `capacity` frames of poses of `dim` numbers.
    pub fn new(capacity: usize, dim: usize) -> Self {
        let capacity = capacity.max(1);
        Self { data: vec![0.0; capacity * (3 + dim)], dim, capacity, first: 0, len: 0 }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn clear(&mut self) {
        self.len = 0;
    }

    pub fn push(&mut self, root: Root, pose: &[f32]) {
        assert_eq!(pose.len(), self.dim, "a pose of the recording's size");
        let slot = if self.len == self.capacity {
            let s = self.first;
            self.first = (self.first + 1) % self.capacity;
            s
        } else {
            self.len += 1;
            (self.first + self.len - 1) % self.capacity
        };
        let row = &mut self.data[slot * (3 + self.dim)..(slot + 1) * (3 + self.dim)];
        row[..3].copy_from_slice(&[root.position.x, root.position.y, root.heading]);
        row[3..].copy_from_slice(pose);
    }

    /// The frames kept, oldest first: root and pose.
    pub fn frames(&self) -> impl Iterator<Item = (Root, &[f32])> {
        (0..self.len).map(move |k| {
            let slot = (self.first + k) % self.capacity;
            let row = &self.data[slot * (3 + self.dim)..(slot + 1) * (3 + self.dim)];
            (Root::new(Vec2::new(row[0], row[1]), row[2]), &row[3..])
        })
    }

    /// The poses kept, oldest first.
    pub fn poses(&self) -> impl Iterator<Item = &[f32]> {
        self.frames().map(|(_, p)| p)
    }

    /// The world frames of the last `frames` frames (all, if fewer are kept).
    pub fn world_frames(&self, layout: &PoseLayout, rig: &Rig, frames: usize) -> Vec<WorldFrame> {
        let axes = rig.axes();
        let skip = self.len.saturating_sub(frames);
        self.frames()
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

    #[test]
    fn keeps_the_last_frames_up_to_its_capacity() {
        let mut r = Recording::new(3, 1);
        for k in 0..5 {
            r.push(Root::new(Vec2::new(k as f32, 0.0), 0.1 * k as f32), &[k as f32]);
        }
        assert_eq!(r.poses().map(|p| p[0]).collect::<Vec<_>>(), vec![2.0, 3.0, 4.0]);
        assert_eq!(r.frames().map(|(root, _)| root.position.x).collect::<Vec<_>>(), vec![2.0, 3.0, 4.0]);
        r.clear();
        r.push(Root::default(), &[9.0]);
        assert_eq!(r.poses().map(|p| p[0]).collect::<Vec<_>>(), vec![9.0]);
    }
}
