//! The Maze runner's hierarchy on the shipped decoder and Target policy: the high-level action
//! is a target the low level walks to, a wall ends the episode, and only a Target policy may be
//! the low level.

use glam::Vec2;
use mvae::character::Root;
use mvae::controller::hierarchy::LowLevel;
use mvae::controller::policy::Policy;
use mvae::dataset::Dataset;
use mvae::env::Envs;
use mvae::model::MotionModel;
use mvae::task::maze::{Walls, START_CLEARANCE, START_RUNWAY};
use mvae::task::{Maze, FOOT};
use std::sync::Arc;

fn setup() -> (MotionModel, Dataset, LowLevel) {
    let model = MotionModel::from_bytes(include_bytes!("../../assets/mvae.safetensors")).unwrap();
    let data = Dataset::from_bytes(include_bytes!("../../assets/clips.safetensors")).unwrap();
    let low = LowLevel::new(Policy::from_bytes(include_bytes!("../../assets/target.safetensors")).unwrap(), &model).unwrap();
    (model, data, low)
}

#[test]
fn the_high_level_action_is_a_target_the_low_level_walks_to() {
    let (model, data, low) = setup();
    // An open 200 m square: no wall within reach.
    let open = Walls { segments: vec![[Vec2::new(-100.0, -100.0), Vec2::new(100.0, -100.0)]], half_extent: 100.0 };
    let maze = Maze { walls: Arc::new(open), ..Maze::default() };
    let mut envs = Envs::new(&model, &data, maze, Some(low), 2, 1);
    assert_eq!(envs.action_size(&model), LowLevel::ACTION);
    let pose = data.frame(data.clips[0].mid_motion()).to_vec();
    for i in 0..2 {
        envs.place(&model, i, &pose, Root::new(Vec2::ZERO, 0.0));
    }
    // Character 0's target is always 40 ft to its left (it turns left, round and round),
    // character 1's straight ahead (it walks on, each step along its own facing: the target moves
    // with that facing, so the sway of a run, which a real target would correct, adds up freely
    // here and the heading itself is not asked to stay put).
    let mut turned = [0f32; 2];
    let (mut forward, mut sideways) = (0f32, 0f32);
    for _ in 0..150 {
        envs.step(&model, &data, &[1.0, 0.0, 0.0, 1.0]);
        for (i, t) in turned.iter_mut().enumerate() {
            *t += envs.chars.pose(i)[2];
        }
        // Root velocity in the previous frame's facing: x left, z forward (metres per frame).
        sideways += envs.chars.pose(1)[0];
        forward += envs.chars.pose(1)[1];
    }
    assert!(turned[0].to_degrees() > 90.0, "sent left, turned {}°", turned[0].to_degrees());
    assert!(
        forward > 4.0 && forward > 5.0 * sideways.abs() && turned[1].abs() < turned[0] / 2.0,
        "sent ahead: {forward} m forward, {sideways} m sideways in its own facing, turned {}° (left: {}°)",
        turned[1].to_degrees(),
        turned[0].to_degrees()
    );
}

#[test]
fn a_wall_ends_the_episode_and_restarts_clear_of_the_walls() {
    let (model, data, low) = setup();
    let mut envs = Envs::new(&model, &data, Maze::default(), Some(low), 1, 2);
    let walls = envs.tasks[0].walls.clone();
    // Just inside the outer wall at x = −80 ft, facing it (heading −π/2 faces world −x), sent ahead.
    let pose = data.frame(data.clips[0].mid_motion()).to_vec();
    envs.place(&model, 0, &pose, Root::new(Vec2::new(-78.0 * FOOT, 0.0), -std::f32::consts::FRAC_PI_2));
    let mut ended = None;
    for frame in 0..300 {
        let s = envs.step(&model, &data, &[0.0, 1.0]);
        if s.terminal[0] {
            ended = Some((frame, s.rewards[0], s.diverged[0]));
            break;
        }
    }
    let (frame, reward, diverged) = ended.expect("walked into the wall");
    assert!(!diverged && reward == -envs.tasks[0].wall_penalty && frame < 150, "frame {frame}, reward {reward}");
    let root = envs.chars.roots[0];
    assert!(walls.distance(root.position) >= START_CLEARANCE, "restarted clear of the walls");
    assert!(walls.ray(root.position, root.local_to_world_2d(Vec2::Y), START_RUNWAY) >= START_RUNWAY, "facing open floor");
    assert_eq!((envs.tasks[0].visits(), envs.tasks[0].hit), (1, false));
}

#[test]
fn only_a_target_policy_can_be_the_low_level() {
    let model = MotionModel::from_bytes(include_bytes!("../../assets/mvae.safetensors")).unwrap();
    let joystick = Policy::from_bytes(include_bytes!("../../assets/joystick.safetensors")).unwrap();
    let err = LowLevel::new(joystick, &model).err().expect("a Joystick policy is refused").to_string();
    assert!(err.contains("joystick") && err.contains("target"), "{err}");
}
