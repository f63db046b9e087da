//! Tasks (paper, Section 6): what the character is asked to do, what a policy observes of it and
//! the reward, one file per task. The trainer and the page run the same code; the episode
//! machinery (many characters, resets) is [`crate::env`].
//!
//! Units are metres, radians and frames (30 Hz). Rewards are computed in **feet per frame**, as
//! in the authors' code, so that the paper's weights (the 20 bonus, the 0.8 energy penalty, the
//! Joystick's speed error) keep the balance they were tuned with.

pub mod joystick;
pub mod maze;
pub mod path;
pub mod target;
pub mod timed_target;

pub use joystick::Joystick;
pub use maze::Maze;
pub use path::PathFollower;
pub use target::Target;
pub use timed_target::TimedTarget;

use crate::character::Root;
use crate::pose::PoseLayout;
use glam::Vec2;
use rand::rngs::SmallRng;
use rand::Rng;

pub const FOOT: f32 = 0.3048;
/// Frames per episode of most tasks (the authors' code; the paper says "typically 1000").
pub const EPISODE_FRAMES: usize = 1200;
/// Frames per second of the data and the simulation.
pub const FPS: f32 = 30.0;

/// A task for one character; a policy observes the pose followed by [`Task::observe`]'s numbers.
pub trait Task: Clone {
    /// The name in policy files and on the command line.
    const NAME: &'static str;
    /// How many numbers the task adds to the pose in the observation.
    const FEATURES: usize;
    /// Frames per episode (the Maze's are 1500).
    const EPISODE_FRAMES: usize = EPISODE_FRAMES;
    /// Where a new episode puts the character: by default the origin with a random facing.
    fn start(&mut self, rng: &mut SmallRng) -> Root {
        Root::new(Vec2::ZERO, rng.random_range(-std::f32::consts::PI..std::f32::consts::PI))
    }
    /// A new episode with the character at `root`.
    fn reset(&mut self, root: &Root, rng: &mut SmallRng);
    /// The task's observation (root space), `FEATURES` numbers.
    fn observe(&self, root: &Root, out: &mut [f32]);
    /// The reward of one frame in which the character moved `before` → `after` with the new
    /// `pose` (feature units); the task moves on here (new targets, new commands).
    fn step(&mut self, before: &Root, after: &Root, pose: &[f32], layout: &PoseLayout, rng: &mut SmallRng) -> f32;
    /// Targets reached (or commands met) so far in this episode, for progress readouts.
    fn successes(&self) -> usize {
        0
    }
    /// The last step ended the episode (the Maze's wall contact): a true terminal.
    fn ended(&self) -> bool {
        false
    }
}

/// Distance from `p` to the segment `a`–`b` (its ends included).
pub fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let e = b - a;
    p.distance(a + e * ((p - a).dot(e) / e.length_squared().max(1e-12)).clamp(0.0, 1.0))
}

/// The paper's energy E of one frame (§6.1): root velocity² + turning² + the mean over joints of
/// their velocity², per frame, lengths in feet.
pub fn energy(pose: &[f32], layout: &PoseLayout) -> f32 {
    let rv = &pose[PoseLayout::ROOT_VELOCITY];
    let joints = (0..layout.joints).map(|j| layout.velocity(pose, j).length_squared()).sum::<f32>() / layout.joints as f32;
    (rv[0] * rv[0] + rv[1] * rv[1] + joints) / (FOOT * FOOT) + rv[2] * rv[2]
}

/// For the tasks' tests: `task` reset at `root`, with a one-joint pose layout, a still pose of it
/// and the seeded generator the steps go on with.
#[cfg(test)]
pub(crate) fn started<T: Task>(task: &mut T, root: &Root, seed: u64) -> (PoseLayout, Vec<f32>, SmallRng) {
    use rand::SeedableRng;
    let layout = PoseLayout::new(1);
    let mut rng = SmallRng::seed_from_u64(seed);
    task.reset(root, &mut rng);
    (layout, vec![0.0; layout.dim()], rng)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn energy_by_hand() {
        let layout = PoseLayout::new(2);
        let mut pose = vec![0.0; layout.dim()];
        pose[..3].copy_from_slice(&[0.3048, 0.0, 0.5]); // 1 ft sideways, 0.5 rad
        let v = layout.velocities().start;
        pose[v..v + 3].copy_from_slice(&[0.0, 2.0 * FOOT, 0.0]); // joint 0: 2 ft/frame; joint 1 still
                                                                 // 1 + 0.25 + (4 + 0) / 2
        assert!((energy(&pose, &layout) - 3.25).abs() < 1e-5, "{}", energy(&pose, &layout));
    }
}
