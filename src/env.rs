//! Episodes of a task for a batch of characters (paper §5): the MVAE decoder is the world's
//! dynamics and a controller's action `a ∈ [−1, 1]^Z` is the latent `z = 4a`. One decoder call
//! steps every character. PPO training and the page's policy cells run the same code.
//!
//! The hierarchy (the Maze runner, paper §6.4) wraps the task here, as environment wrappers do:
//! with a [`LowLevel`] controller the policy's actions are targets it walks to, and the task
//! itself knows nothing of policies.

use crate::character::Root;
use crate::controller::hierarchy::LowLevel;
use crate::controller::policy::Policy;
use crate::controller::{random_latents, Characters};
use crate::dataset::Dataset;
use crate::divergence::character_diverged;
use crate::model::MotionModel;
use crate::task::Task;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

/// z = ACTION_SCALE · a (the authors' `action_scale`): actions within ±1 reach ±4 σ of the prior.
pub const ACTION_SCALE: f32 = 4.0;

/// Action width of a policy for `model`, through `low_level` if there is one: the latent, or the
/// low level's targets.
pub fn action_size(model: &MotionModel, low_level: Option<&LowLevel>) -> usize {
    low_level.map_or(model.latent_size(), |_| LowLevel::ACTION)
}

pub struct Envs<T: Task> {
    pub chars: Characters,
    pub tasks: Vec<T>,
    /// The hierarchy's low level; `None`: the policy acts on the latent directly.
    pub low_level: Option<LowLevel>,
    /// Characters reset because their pose stopped being finite (each such step ends an episode).
    pub diverged: usize,
    rng: SmallRng,
}

/// What one step gave each character.
#[derive(Clone, Debug, Default)]
pub struct Step {
    pub rewards: Vec<f32>,
    /// The character's pose diverged ([`crate::divergence`]) or its reward is not finite.
    pub diverged: Vec<bool>,
    /// The episode ended (a true terminal): it diverged or the task ended it ([`Task::ended`]);
    /// the character was reset.
    pub terminal: Vec<bool>,
}

impl<T: Task> Envs<T> {
    /// `n` characters doing copies of `task`, through `low_level` if there is one, each starting
    /// as [`Envs::reset`] says.
    pub fn new(model: &MotionModel, data: &Dataset, task: T, low_level: Option<LowLevel>, n: usize, seed: u64) -> Self {
        let pose = data.frame(0);
        let chars = Characters::new(model, &vec![pose; n], vec![Root::default(); n]);
        let mut e = Self { chars, tasks: vec![task; n], low_level, diverged: 0, rng: SmallRng::seed_from_u64(seed) };
        e.reset_all(model, data);
        e
    }

    pub fn len(&self) -> usize {
        self.tasks.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tasks.is_empty()
    }

    /// Observation width: the pose, then the task's features.
    pub fn observation_size(model: &MotionModel) -> usize {
        model.frame_size() + T::FEATURES
    }

    /// Action width of a policy here: the latent, or the low level's targets.
    pub fn action_size(&self, model: &MotionModel) -> usize {
        action_size(model, self.low_level.as_ref())
    }

    /// A new episode for character `i`: a random mocap frame of any clip (mirrors included) where
    /// the task starts it (paper §5; the authors' code starts from one fixed pose).
    pub fn reset(&mut self, model: &MotionModel, data: &Dataset, i: usize) {
        let frame = self.rng.random_range(0..data.num_frames());
        let root = self.tasks[i].start(&mut self.rng);
        self.place(model, i, data.frame(frame), root);
    }

    /// A new episode for character `i` from `pose` (feature units) at `root`.
    pub fn place(&mut self, model: &MotionModel, i: usize, pose: &[f32], root: Root) {
        self.chars.place(model, i, pose, root);
        self.tasks[i].reset(&root, &mut self.rng);
    }

    pub fn reset_all(&mut self, model: &MotionModel, data: &Dataset) {
        for i in 0..self.len() {
            self.reset(model, data, i);
        }
    }

    /// Every character's observation, `n × observation_size` row major: the raw pose (feature
    /// units, not normalised, as in the authors' code) and the task's root-space features.
    pub fn observe(&self, out: &mut Vec<f32>) {
        let f = self.chars.pose(0).len();
        out.clear();
        for (i, t) in self.tasks.iter().enumerate() {
            out.extend_from_slice(self.chars.pose(i));
            let at = out.len();
            out.resize(at + T::FEATURES, 0.0);
            t.observe(&self.chars.roots[i], &mut out[at..]);
        }
        debug_assert_eq!(out.len(), self.len() * (f + T::FEATURES));
    }

    /// One step under `policy`: each character takes its mean action or a random latent (the
    /// prior's `z ~ N(0, I)`, as the action `z / 4`): with probability `p_random` (the paper's
    /// variations, §6.3, which do not say which distribution), and always while its motion type is
    /// an action ([`Characters::motion_type`] not locomotion). The task policies are trained on
    /// locomotion: one choosing the latents through an action steers it back to walking (issue 36
    /// measured a raise shown in 42 % of triggers under the Joystick, 92 % under the prior).
    pub fn step_policy(&mut self, model: &MotionModel, data: &Dataset, policy: &Policy, p_random: f32) -> candle_core::Result<Step> {
        let mut obs = Vec::new();
        self.observe(&mut obs);
        let mut actions = self.latent_actions(&policy.act(&obs, self.len())?)?;
        for (i, a) in actions.chunks_exact_mut(model.latent_size()).enumerate() {
            let in_action = self.chars.motion_type(i) != 0;
            if in_action || (p_random > 0.0 && self.rng.random::<f32>() < p_random) {
                let z = random_latents(&mut self.rng, a.len());
                a.iter_mut().zip(z).for_each(|(a, z)| *a = z / ACTION_SCALE);
            }
        }
        Ok(self.step_latent(model, data, &actions))
    }

    /// A policy's actions as latent actions: themselves, or through the low level.
    fn latent_actions(&self, actions: &[f32]) -> candle_core::Result<Vec<f32>> {
        match &self.low_level {
            Some(low) => low.actions(&self.chars, actions),
            None => Ok(actions.to_vec()),
        }
    }

    /// Apply a policy's `actions` (`n ×` [`Envs::action_size`]) for one frame and score it.
    pub fn step(&mut self, model: &MotionModel, data: &Dataset, actions: &[f32]) -> Step {
        let latent = self.latent_actions(actions).expect("the low-level policy's shapes were checked when it was loaded");
        self.step_latent(model, data, &latent)
    }

    /// Apply latent actions (`n × Z`, clamped to ±1, scaled to z) for one frame and score it.
    pub fn step_latent(&mut self, model: &MotionModel, data: &Dataset, actions: &[f32]) -> Step {
        let z: Vec<f32> = actions.iter().map(|a| a.clamp(-1.0, 1.0) * ACTION_SCALE).collect();
        let before = self.chars.roots.clone();
        self.chars.step(model, &z);
        let n = self.len();
        let mut s = Step { rewards: vec![0.0; n], diverged: vec![false; n], terminal: vec![false; n] };
        let (layout, sk) = (model.info.layout, &model.info.skeleton);
        for (i, before) in before.iter().enumerate() {
            let pose = self.chars.pose(i);
            let reward = if character_diverged(sk, &layout, pose, &self.chars.roots[i]) {
                f32::NAN
            } else {
                self.tasks[i].step(before, &self.chars.roots[i], pose, &layout, &mut self.rng)
            };
            if reward.is_finite() {
                s.rewards[i] = reward;
                s.terminal[i] = self.tasks[i].ended();
            } else {
                self.diverged += 1;
                s.diverged[i] = true;
                s.terminal[i] = true;
            }
            if s.terminal[i] {
                self.reset(model, data, i);
            }
        }
        s
    }
}
