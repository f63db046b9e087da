//! Controllers choose the latent `z` that drives the decoder each step (paper, Sections 4–5).
//! [`Characters`] is the shared state they act on: a batch of characters, each a current pose and a
//! root in the world.

pub mod hierarchy;
pub mod mpc;
pub mod policy;

use crate::character::Root;
use crate::divergence::{character_diverged, restart_root};
use crate::model::{fill_one_hot, Condition, MotionModel};
use rand::rngs::SmallRng;
use rand::Rng;
use rand_distr::StandardNormal;

/// Decoder steps an action's motion type is forced for (paper, "Acyclic Motions": "forcing the
/// target motion type for 10 frames helps with RL training and does not cause significant motion
/// artifacts").
pub const ACTION_STEPS: usize = 10;

/// A batch of characters advanced together by one decoder call per step.
#[derive(Clone)]
pub struct Characters {
    /// Current poses, normalised, and motion types: `B × C`, the decoder's condition.
    cond: Vec<f32>,
    /// Each character's motion type: 0, locomotion, unless an action is forced
    /// ([`Characters::force_motion_type`]); set here, a type holds until changed.
    pub motion_types: Vec<usize>,
    /// Decoder steps each character's forced type has left; after the last, it is back to type 0.
    forced: Vec<usize>,
    /// Current poses in feature units, `B × F` row major.
    pub poses: Vec<f32>,
    pub roots: Vec<Root>,
    /// Expert blending coefficients of the last step, `B × E`.
    pub gates: Vec<f32>,
    frame_size: usize,
}

impl Characters {
    /// Characters starting from the given poses (feature units) and roots.
    pub fn new(model: &MotionModel, poses: &[&[f32]], roots: Vec<Root>) -> Self {
        let f = model.frame_size();
        assert_eq!(poses.len(), roots.len(), "one root per pose");
        let flat: Vec<f32> = poses.iter().flat_map(|p| p.iter().copied()).collect();
        let mut norm = flat.clone();
        model.info.norm.normalise(&mut norm);
        let e = model.info.config.num_experts;
        let cond = model.conditions(norm, |_| 0);
        let n = roots.len();
        Self { cond, motion_types: vec![0; n], forced: vec![0; n], poses: flat, roots, gates: vec![1.0 / e as f32; n * e], frame_size: f }
    }

    pub fn len(&self) -> usize {
        self.roots.len()
    }

    pub fn is_empty(&self) -> bool {
        self.roots.is_empty()
    }

    pub fn pose(&self, i: usize) -> &[f32] {
        &self.poses[i * self.frame_size..(i + 1) * self.frame_size]
    }

    /// Put character `i` at `root` in `pose` (feature units), as after a reset.
    pub fn place(&mut self, model: &MotionModel, i: usize, pose: &[f32], root: Root) {
        let (f, c) = (self.frame_size, model.info.config.condition_size());
        self.poses[i * f..(i + 1) * f].copy_from_slice(pose);
        let mut norm = pose.to_vec();
        model.info.norm.normalise(&mut norm);
        let cond = model.conditions(norm, |_| self.motion_types[i]);
        self.cond[i * c..(i + 1) * c].copy_from_slice(&cond);
        self.roots[i] = root;
    }

    /// Trigger an action (paper, "Acyclic Motions"): character `i`'s next `steps` decoder steps
    /// are conditioned on motion type `t`, and then on locomotion (type 0) again. The paper forces
    /// a type for [`ACTION_STEPS`].
    pub fn force_motion_type(&mut self, model: &MotionModel, i: usize, t: usize, steps: usize) {
        let (f, c) = (self.frame_size, model.condition_size());
        assert!(t < c - f, "motion type {t} of a model with {} types", c - f);
        let t = if steps > 0 { t } else { 0 };
        (self.motion_types[i], self.forced[i]) = (t, steps);
        fill_one_hot(&mut self.cond[i * c + f..(i + 1) * c], t);
    }

    /// Steps left of character `i`'s forced motion type (0 when none is forced).
    pub fn forced_steps(&self, i: usize) -> usize {
        self.forced[i]
    }

    /// If character `i` diverged ([`crate::divergence`]), start it again in `pose` where it
    /// stood (or at the origin if its root was lost too); says whether it did.
    pub fn restart_if_diverged(&mut self, model: &MotionModel, i: usize, pose: &[f32]) -> bool {
        let (m, root) = (&model.info, self.roots[i]);
        let diverged = character_diverged(&m.skeleton, &m.layout, self.pose(i), &root);
        if diverged {
            self.place(model, i, pose, restart_root(root));
        }
        diverged
    }

    /// Advance every character by one decoder step with latents `z` (`B × Z`, row major).
    pub fn step(&mut self, model: &MotionModel, z: &[f32]) {
        let (next, gates) = model.decode_slices(Condition::Rows(&self.cond), z, self.len());
        let mut poses = next.clone();
        for (t, left) in self.motion_types.iter_mut().zip(&mut self.forced).filter(|(_, left)| **left > 0) {
            *left -= 1;
            if *left == 0 {
                *t = 0;
            }
        }
        self.cond = model.conditions(next, |i| self.motion_types[i]);
        model.info.norm.denormalise(&mut poses);
        self.poses = poses;
        self.gates = gates;
        for (i, r) in self.roots.iter_mut().enumerate() {
            r.integrate(&self.poses[i * self.frame_size..(i + 1) * self.frame_size]);
        }
    }

    /// One step of the paper's random walk: a fresh `z ~ N(0, I)` per character.
    pub fn random_walk_step(&mut self, model: &MotionModel, rng: &mut SmallRng) {
        let z = random_latents(rng, self.len() * model.latent_size());
        self.step(model, &z)
    }
}

/// `n` samples of N(0, 1).
pub fn random_latents(rng: &mut SmallRng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.sample::<f32, _>(StandardNormal)).collect()
}
