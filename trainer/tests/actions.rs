//! Actions (issue 36) end to end on a toy: a typed MVAE trained on a walk and a left-hand raise,
//! the raise triggered from the walk by `eval-actions`' code, and its measures of the mocap.

use mvae::action::Signature;
use mvae::character::Root;
use mvae::controller::policy::{Policy, PolicyConfig, PolicyInfo};
use mvae::dataset::{Clip, Dataset};
use mvae::env::Envs;
use mvae::model::{MotionModel, MvaeConfig};
use mvae::pose::PoseLayout;
use mvae::skeleton::Skeleton;
use mvae::task::Joystick;
use trainer::eval_actions::{evaluate, Driver};
use trainer::ppo::{Ppo, PpoConfig};
use trainer::train::{TrainConfig, Trainer};

const NAMES: [&str; 7] = ["Hips", "Chest", "Head", "Hand_L", "Hand_R", "Toes_L", "Toes_R"];

/// Feature rows of a clip from root-space joint positions per frame and the root's forward step
/// into each frame (m): velocities are the positions' differences, orientations fixed.
fn rows(layout: &PoseLayout, positions: &[[[f32; 3]; 7]], step: impl Fn(usize) -> f32) -> Vec<Vec<f32>> {
    (1..positions.len())
        .map(|t| {
            let (mut r, step) = (vec![0.0; layout.dim()], step(t));
            r[1] = step;
            for j in 0..7 {
                for a in 0..3 {
                    r[layout.positions().start + 3 * j + a] = positions[t][j][a];
                    let moved = if a == 2 { step } else { 0.0 };
                    r[layout.velocities().start + 3 * j + a] = positions[t][j][a] - positions[t - 1][j][a] + moved;
                }
                r[layout.orientations().start + 6 * j..][..6].copy_from_slice(&[0.0, 0.0, 1.0, 0.0, 1.0, 0.0]);
            }
            r
        })
        .collect()
}

/// A pose: standing joints, the left hand `lift` m up, the feet swinging by `phase` (their
/// stride `swing` times a walk's).
fn pose(lift: f32, phase: f32, swing: f32) -> [[f32; 3]; 7] {
    let s = phase.sin() * 0.2 * swing;
    [
        [0.0, 1.0, 0.0],
        [0.0, 1.3, 0.0],
        [0.0, 1.6, 0.0],
        [0.2, 0.9 + lift, 0.0],
        [-0.2, 0.9, 0.0],
        [0.1, 0.05 + 0.05 * swing * phase.cos(), s],
        [-0.1, 0.05 - 0.05 * swing * phase.cos(), -s],
    ]
}

fn toy() -> Dataset {
    let layout = PoseLayout::new(7);
    let parents = vec![-1, 0, 1, 1, 1, 0, 0];
    let rest = pose(0.0, 0.0, 0.0).map(glam::Vec3::from);
    let bone_lengths = (0..7).map(|j| if j == 0 { 0.0 } else { (rest[j] - rest[parents[j] as usize]).length() }).collect();
    let skeleton = Skeleton { names: NAMES.map(String::from).to_vec(), parents, bone_lengths, rig: None };
    let clip =
        |name: &str| Clip { name: name.into(), start: 0, end: 0, content: None, style: None, mirrored: false, sources: vec![], trimmed: 0 };
    // A walk at 1 m/s, feet swinging once a second; a raise: 10 still frames, the hand up to 0.9 m
    // above its rest (0.2 m above the head) and down over 40, 10 still; and as the import makes
    // them, walks stopping over a second into the raise, typed as the raise.
    let phase = |t: usize| std::f32::consts::TAU * t as f32 / 30.0;
    let walk: Vec<_> = (0..241).map(|t| pose(0.0, phase(t), 1.0)).collect();
    let raise: Vec<_> = (0..61)
        .map(|t| {
            let k = (t as f32 - 10.0).clamp(0.0, 40.0) / 40.0;
            pose(0.9 * (std::f32::consts::PI * k).sin(), 0.0, 0.0)
        })
        .collect();
    let slowing = |t: usize| (1.0 - t as f32 / 30.0).max(0.0);
    let stopping =
        |start: usize| -> Vec<_> { (0..30).map(|t| pose(0.0, phase(start + t), slowing(t))).chain(raise.iter().copied()).collect() };
    let clips = vec![
        (clip("walk"), rows(&layout, &walk, |_| 1.0 / 30.0)),
        (clip("raise"), rows(&layout, &raise, |_| 0.0)),
        (clip("stop-a"), rows(&layout, &stopping(0), |t| slowing(t) / 30.0)),
        (clip("stop-b"), rows(&layout, &stopping(15), |t| slowing(t) / 30.0)),
    ];
    Dataset::new(layout, skeleton, clips, 30.0).with_clip_types(vec!["locomotion".into(), "raise-left".into()], &[0, 1, 1, 1])
}

#[test]
fn a_raise_triggered_from_a_walk_shows_and_the_mocap_measures_agree() {
    let d = toy();
    let sig = Signature::of("raise-left", &d.skeleton).unwrap();
    let raised = (0..d.num_frames()).filter(|&i| sig.shows(&d.layout, d.frame(i))).count();
    assert!(raised > 0 && (d.clips[0].start..d.clips[0].end).all(|i| !sig.shows(&d.layout, d.frame(i))));
    let cfg = MvaeConfig { latent_size: 4, hidden_size: 32, num_experts: 2, gate_hidden_size: 16, ..MvaeConfig::for_dataset(&d) };
    let train =
        TrainConfig { epochs: [20, 0, 0], batch_size: 16, rollout: 4, lr: 3e-3, rollouts_per_epoch: Some(512), ..TrainConfig::default() };
    let mut t = Trainer::new(&d, cfg.clone(), train).unwrap();
    while t.epoch < t.cfg.total_epochs() {
        t.run_epoch(|_, _, _, _| {}).unwrap();
    }
    let model = MotionModel::from_bytes(&t.export_decoder(false)).unwrap();
    let v = evaluate(&model, &d, 20, 10, Driver::RandomWalk, 3).unwrap();
    let a = &v["actions"][0];
    assert_eq!(a["type"], "raise-left");
    assert_eq!(a["mocap_signature_rate"], 1.0, "both raise clips show it");
    assert!(a["success_rate"].as_f64().unwrap() >= 0.9, "{a}");
    assert_eq!(a["diverged"], 0, "{a}");
    // Under a Joystick policy (one whose output layer is zero: it always asks for z = 0, the
    // prior's mean), the forced type raises the hand as well; a policy for another task is refused.
    let policy = |task: &str, bias: f32| {
        let cfg = PolicyConfig { observation: model.frame_size() + 2, action: model.latent_size(), hidden: vec![16, 16] };
        let info = PolicyInfo { config: cfg.clone(), task: task.into(), pose: model.frame_size(), decoder: model.file_hash.clone() };
        let mut ppo = Ppo::new(cfg, PpoConfig { envs: 2, ..PpoConfig::default() }).unwrap();
        let mut output: Vec<_> = ppo.net.entries.iter().filter(|e| e.name.starts_with("actor.2.")).map(|e| e.name.as_str()).collect();
        output.sort();
        assert_eq!(output, ["actor.2.bias", "actor.2.weight"], "the output layer's weight and bias");
        for e in ppo.net.entries.iter().filter(|e| e.name.starts_with("actor.2.")) {
            ppo.params[e.range()].fill(if e.name.ends_with("bias") { bias } else { 0.0 });
        }
        Policy::from_bytes(&ppo.policy_bytes(&info, &serde_json::json!({}))).unwrap()
    };
    let joystick = policy("joystick", 0.0);
    let v = evaluate(&model, &d, 20, 10, Driver::Joystick(&joystick), 3).unwrap();
    let a = &v["actions"][0];
    assert!(v["driver"].as_str().unwrap().starts_with("Joystick policy"), "{}", v["driver"]);
    assert!(a["success_rate"].as_f64().unwrap() >= 0.9, "{a}");
    assert_eq!(a["diverged"], 0, "{a}");
    // A policy that always asks for z = 4 tanh(2) ≈ 3.9 in every dimension chooses the latents of a character
    // in locomotion, and none of one in an action: the prior's do (Envs::step_policy).
    let pushy = policy("joystick", 2.0);
    let mut envs = Envs::new(&model, &d, Joystick::default(), None, 2, 5);
    let walk = d.frame(d.clips[0].mid_motion());
    (0..2).for_each(|i| envs.place(&model, i, walk, Root::default()));
    envs.chars.force_motion_type(1, 1, 10);
    let mut pushed = envs.chars.clone();
    pushed.step(&model, &vec![4.0 * 2f32.tanh(); 2 * model.latent_size()]);
    envs.step_policy(&model, &d, &pushy, 0.0).unwrap();
    assert_eq!(envs.chars.pose(0), pushed.pose(0), "in locomotion the policy's latent");
    assert_ne!(envs.chars.pose(1), pushed.pose(1), "in an action the prior's latent");
    let target = policy("target", 0.0);
    assert!(evaluate(&model, &d, 5, 10, Driver::Joystick(&target), 3).unwrap_err().to_string().contains("target task"));
    // A model without types has no actions to evaluate.
    let plain =
        Trainer::new(&d, MvaeConfig { motion_types: vec![], ..cfg }, TrainConfig { batch_size: 4, shards: 1, ..Default::default() })
            .unwrap();
    let plain = MotionModel::from_bytes(&plain.export_decoder(false)).unwrap();
    assert!(evaluate(&plain, &d, 5, 10, Driver::RandomWalk, 3).unwrap_err().to_string().contains("no motion types"));
}
