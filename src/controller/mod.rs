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
    /// Current pose representations, normalised, `B × X`: the decoder's condition. In a model
    /// with motion types the last columns are the type, as the decoder predicted it.
    cond: Vec<f32>,
    /// Each character's forced motion type and the decoder steps it has left.
    forced: Vec<Option<(usize, usize)>>,
    /// Current poses in feature units, `B × F` row major.
    pub poses: Vec<f32>,
    pub roots: Vec<Root>,
    /// Expert blending coefficients of the last step, `B × E`.
    pub gates: Vec<f32>,
    frame_size: usize,
    pose_size: usize,
}

impl Characters {
    /// Characters starting from the given poses (feature units) and roots, in locomotion (the
    /// first motion type, where the model has types).
    pub fn new(model: &MotionModel, poses: &[&[f32]], roots: Vec<Root>) -> Self {
        let (f, x) = (model.frame_size(), model.pose_size());
        assert_eq!(poses.len(), roots.len(), "one root per pose");
        let flat: Vec<f32> = poses.iter().flat_map(|p| p.iter().copied()).collect();
        let mut norm = flat.clone();
        model.info.norm.normalise(&mut norm);
        let e = model.info.config.num_experts;
        let cond = model.representations(norm, |_| 0);
        let n = roots.len();
        Self { cond, forced: vec![None; n], poses: flat, roots, gates: vec![1.0 / e as f32; n * e], frame_size: f, pose_size: x }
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

    /// Character `i`'s motion type columns (the decoder's prediction, or the forced one-hot;
    /// empty for a model without types).
    pub fn motion_type_columns(&self, i: usize) -> &[f32] {
        &self.cond[i * self.pose_size + self.frame_size..(i + 1) * self.pose_size]
    }

    /// Character `i`'s motion type: the largest of its type columns (0 without types).
    pub fn motion_type(&self, i: usize) -> usize {
        let c = self.motion_type_columns(i);
        (0..c.len()).max_by(|&a, &b| c[a].total_cmp(&c[b])).unwrap_or(0)
    }

    /// Put character `i` at `root` in `pose` (feature units), as after a reset: in locomotion,
    /// nothing forced.
    pub fn place(&mut self, model: &MotionModel, i: usize, pose: &[f32], root: Root) {
        let (f, x) = (self.frame_size, self.pose_size);
        self.poses[i * f..(i + 1) * f].copy_from_slice(pose);
        let mut norm = pose.to_vec();
        model.info.norm.normalise(&mut norm);
        self.cond[i * x..(i + 1) * x].copy_from_slice(&model.representations(norm, |_| 0));
        self.forced[i] = None;
        self.roots[i] = root;
    }

    /// Trigger an action (paper, "Acyclic Motions"): character `i`'s next `steps` decoder steps
    /// are conditioned on motion type `t` in place of the type the decoder predicts; after them
    /// the prediction goes on from where the forced steps led (into the action, then out of it
    /// as the data does). The paper forces a type for [`ACTION_STEPS`].
    pub fn force_motion_type(&mut self, i: usize, t: usize, steps: usize) {
        let types = self.pose_size - self.frame_size;
        assert!(t < types, "motion type {t} of a model with {types} types");
        self.forced[i] = (steps > 0).then_some((t, steps));
        if steps > 0 {
            let x = self.pose_size;
            fill_one_hot(&mut self.cond[i * x + self.frame_size..(i + 1) * x], t);
        }
    }

    /// Steps left of character `i`'s forced motion type (0 when none is forced).
    pub fn forced_steps(&self, i: usize) -> usize {
        self.forced[i].map_or(0, |(_, n)| n)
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
        let (f, x) = (self.frame_size, self.pose_size);
        let mut poses: Vec<f32> = if x == f { next.clone() } else { next.chunks_exact(x).flat_map(|r| &r[..f]).copied().collect() };
        self.cond = next;
        for (i, forced) in self.forced.iter_mut().enumerate() {
            if let Some((t, left)) = forced {
                *left -= 1;
                match *left {
                    0 => *forced = None,
                    _ => fill_one_hot(&mut self.cond[i * x + f..(i + 1) * x], *t),
                }
            }
        }
        model.info.norm.denormalise(&mut poses);
        self.poses = poses;
        self.gates = gates;
        for (i, r) in self.roots.iter_mut().enumerate() {
            r.integrate(&self.poses[i * f..(i + 1) * f]);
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
