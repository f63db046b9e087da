//! Sampling-based control (paper §4.2): N random rollouts of H steps from the current state, apply
//! the first action of the best one, replan every step.
//!
//! [`rollouts`] is the unit of work: rollouts for one share of the samples. The page splits the N
//! samples over Web Workers, each calling it with its own seed, and merges with [`best`].

use super::{random_latents, Characters};
use crate::character::Root;
use crate::model::MotionModel;
use crate::model::{Condition, Precision};
use crate::pose::PoseLayout;
use crate::task::Target;
use glam::Vec2;
use rand::rngs::SmallRng;

/// Result of `n` rollouts.
#[derive(Clone, Debug, Default)]
pub struct Rollouts {
    /// Summed task reward of each rollout.
    pub scores: Vec<f32>,
    /// First latent of each rollout, `n × Z`.
    pub first_z: Vec<f32>,
    /// Root positions along each rollout, `n × (H + 1)`, for drawing.
    pub paths: Vec<Vec2>,
    pub horizon: usize,
}

impl Rollouts {
    /// The form sent between workers: `[n, horizon, scores(n), first_z(n·Z), paths(n·(H+1)·2)]`.
    pub fn pack(&self) -> Vec<f32> {
        let mut v = vec![self.scores.len() as f32, self.horizon as f32];
        v.extend(&self.scores);
        v.extend(&self.first_z);
        v.extend(self.paths.iter().flat_map(|p| [p.x, p.y]));
        v
    }

    /// The inverse of [`Rollouts::pack`]; `None` unless the length matches its header exactly.
    pub fn unpack(v: &[f32], zdim: usize) -> Option<Self> {
        let (n, h) = (*v.first()? as usize, *v.get(1)? as usize);
        if v.len() != 2 + n + n * zdim + n * (h + 1) * 2 {
            return None;
        }
        let (scores, rest) = v[2..].split_at(n);
        let (first_z, paths) = rest.split_at(n * zdim);
        let paths = paths.chunks_exact(2).map(|p| Vec2::new(p[0], p[1])).collect();
        Some(Self { scores: scores.to_vec(), first_z: first_z.to_vec(), paths, horizon: h })
    }
}

/// The numbers after the pose in a packed state: root x, z, heading, target x, z.
const STATE_AFTER_POSE: usize = 5;

/// What planning starts from, sent to workers as `[pose(F), root x, z, heading, target x, z]`.
pub fn pack_state(pose: &[f32], root: Root, target: Vec2) -> Vec<f32> {
    let mut v = pose.to_vec();
    let after: [f32; STATE_AFTER_POSE] = [root.position.x, root.position.y, root.heading, target.x, target.y];
    v.extend(after);
    v
}

/// The inverse of [`pack_state`] for poses of `frame_size` numbers.
pub fn unpack_state(v: &[f32], frame_size: usize) -> Result<(&[f32], Root, Vec2), String> {
    if v.len() != frame_size + STATE_AFTER_POSE {
        return Err(format!("MPC state has {} numbers, expected {}", v.len(), frame_size + STATE_AFTER_POSE));
    }
    let (pose, s) = v.split_at(frame_size);
    Ok((pose, Root::new(Vec2::new(s[0], s[1]), s[2]), Vec2::new(s[3], s[4])))
}

/// The latents of `n` rollouts of `horizon` steps, `z ~ N(0, I)`, step major: `horizon × n × Z`.
pub fn rollout_latents(rng: &mut SmallRng, n: usize, horizon: usize, zdim: usize) -> Vec<f32> {
    random_latents(rng, horizon * n * zdim)
}

/// How much planning one control step does: `samples` rollouts of `horizon` steps, decoded in
/// `precision`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    pub samples: usize,
    pub horizon: usize,
    pub precision: Precision,
}

impl Default for Plan {
    /// The paper's N = 200, H = 4, in f32.
    fn default() -> Self {
        Self { samples: 200, horizon: 4, precision: Precision::F32 }
    }
}

/// `plan.samples` rollouts of `plan.horizon` steps with `z ~ N(0, I)` from one character state.
/// Only roots matter here, so the decoder is asked for whole poses only where a later step is
/// conditioned on them; the first step's shared pose enters the decoder once.
pub fn rollouts(model: &MotionModel, pose: &[f32], root: Root, task: &Target, plan: Plan, rng: &mut SmallRng) -> Rollouts {
    let Plan { samples: n, horizon, precision } = plan;
    let (zdim, x) = (model.latent_size(), model.pose_size());
    let rv = PoseLayout::ROOT_VELOCITY.len();
    let latents = rollout_latents(rng, n, horizon, zdim);
    let mut norm = pose.to_vec();
    model.info.norm.normalise(&mut norm);
    // The planner steers locomotion: from the first motion type, as the decoder predicts it on.
    let mut cond = model.representations(norm, |_| 0);
    let mut velocities = Vec::with_capacity(horizon * n * rv);
    for (h, z) in latents.chunks_exact(n * zdim).enumerate() {
        let c = if h == 0 { Condition::Shared(&cond) } else { Condition::Rows(&cond) };
        if h + 1 < horizon {
            let (next, _) = model.decode_slices_in(precision, c, z, n);
            let v = next.chunks_exact(x).flat_map(|p| &p[PoseLayout::ROOT_VELOCITY]);
            let start = velocities.len();
            velocities.extend(v);
            model.info.norm.denormalise_leading(&mut velocities[start..], rv);
            cond = next;
        } else {
            velocities.extend(model.decode_root_velocities(precision, c, z, n));
        }
    }
    score(task, root, &latents, &velocities, n, horizon)
}

/// Rollouts from `root` scored on `task`, given their `latents` (as [`rollout_latents`] lays
/// them out) and the root velocities each step decoded, `horizon × n × 3` in feature units:
/// the part of planning that does not need the decoder, shared by every decoder that plans
/// (here, and the page's WebGPU rollouts).
pub fn score(task: &Target, root: Root, latents: &[f32], velocities: &[f32], n: usize, horizon: usize) -> Rollouts {
    let rv = PoseLayout::ROOT_VELOCITY.len();
    assert_eq!(velocities.len(), horizon * n * rv, "root velocities of {horizon} steps of {n} rollouts");
    let zdim = latents.len() / (horizon * n).max(1);
    let mut roots = vec![root; n];
    let mut scores = vec![0.0; n];
    let mut paths = vec![root.position; n * (horizon + 1)];
    for (h, step) in velocities.chunks_exact(n * rv).enumerate() {
        for (i, (r, v)) in roots.iter_mut().zip(step.chunks_exact(rv)).enumerate() {
            let before = *r;
            r.integrate(v);
            scores[i] += task.mpc_score(&before, r);
            paths[i * (horizon + 1) + h + 1] = r.position;
        }
    }
    Rollouts { scores, first_z: latents[..n * zdim].to_vec(), paths, horizon }
}

/// Index of the best rollout and its first latent, over one or more shares.
pub fn best<'a>(shares: impl IntoIterator<Item = &'a Rollouts>, zdim: usize) -> Option<(f32, Vec<f32>)> {
    let mut out: Option<(f32, Vec<f32>)> = None;
    for r in shares {
        for (i, s) in r.scores.iter().enumerate() {
            if s.is_finite() && out.as_ref().is_none_or(|(b, _)| s > b) {
                out = Some((*s, r.first_z[i * zdim..(i + 1) * zdim].to_vec()));
            }
        }
    }
    out
}

/// Every rollout's score was not finite, so there is no action to apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AllDiverged;

impl std::fmt::Display for AllDiverged {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("every rollout diverged")
    }
}

impl std::error::Error for AllDiverged {}

/// One control step on one character: plan as `plan` says, apply the best first latent (in f32).
pub fn control_step(
    model: &MotionModel,
    chars: &mut Characters,
    task: &Target,
    plan: Plan,
    rng: &mut SmallRng,
) -> Result<Rollouts, AllDiverged> {
    let r = rollouts(model, chars.pose(0), chars.roots[0], task, plan, rng);
    let (_, z) = best([&r], model.latent_size()).ok_or(AllDiverged)?;
    chars.step(model, &z);
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rollouts_round_trip_and_reject_a_wrong_length() {
        let (n, h, zdim) = (3, 2, 4);
        let r = Rollouts {
            scores: vec![1.0, -2.0, f32::NAN],
            first_z: (0..n * zdim).map(|i| i as f32 * 0.5).collect(),
            paths: (0..n * (h + 1)).map(|i| Vec2::new(i as f32, -(i as f32))).collect(),
            horizon: h,
        };
        let v = r.pack();
        assert_eq!(v.len(), 2 + n + n * zdim + n * (h + 1) * 2);
        let back = Rollouts::unpack(&v, zdim).unwrap();
        assert_eq!((back.horizon, &back.first_z, &back.paths), (h, &r.first_z, &r.paths));
        assert_eq!(back.scores[..2], r.scores[..2]);
        assert!(back.scores[2].is_nan());
        assert!(Rollouts::unpack(&v[..v.len() - 1], zdim).is_none());
        assert!(Rollouts::unpack(&v, zdim + 1).is_none());
        assert!(Rollouts::unpack(&[], zdim).is_none());
    }

    #[test]
    fn state_round_trips_and_a_wrong_length_is_an_error() {
        let pose = [0.1, 0.2, 0.3, 0.4];
        let root = Root::new(Vec2::new(1.5, -2.0), 0.7);
        let v = pack_state(&pose, root, Vec2::new(3.0, 4.0));
        let (p, r, t) = unpack_state(&v, 4).unwrap();
        assert_eq!((p, r, t), (&pose[..], root, Vec2::new(3.0, 4.0)));
        let e = unpack_state(&v, 5).unwrap_err();
        assert!(e.contains("9 numbers, expected 10"), "{e}");
    }
}
