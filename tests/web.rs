//! The browser layer's logic under node: the MPC cell's worker protocol (state packing, rollout
//! shares, sync) and the cells' limits. Drawing needs a canvas and is left to the browser test.
#![cfg(target_arch = "wasm32")]

mod common;

use common::*;
use js_sys::{Array, Float32Array};
use mvae::web::meter::StepRate;
use mvae::web::{mpc_rollouts, ClipPlayer, Clips, JoystickCell, Model, MpcTargetCell, PolicyFile, RandomWalkCell, TargetPolicyCell};
use wasm_bindgen::JsError;
use wasm_bindgen_test::*;

fn load() -> (Model, Clips) {
    (Model::new(MODEL).unwrap(), Clips::new(CLIPS).unwrap())
}

fn shares(parts: &[Vec<f32>]) -> Array {
    parts.iter().map(|p| Float32Array::from(p.as_slice())).collect()
}

/// What a leader worker does: plan on a share of the samples from the page's state and apply it;
/// the page's cell then takes the same state with `sync` and shows the same character.
#[wasm_bindgen_test]
fn a_synced_cell_shows_what_the_planning_cell_computed() {
    let (model, clips) = load();
    let (mut leader, mut page) = (MpcTargetCell::new(&model, &clips, 1).unwrap(), MpcTargetCell::new(&model, &clips, 2).unwrap());
    // A target of the leader's own (the ground under a pixel low in the default view), so that
    // sync has to carry it.
    let first = leader.target();
    assert!(leader.click(0.5, 0.95), "the pixel shows no ground");
    assert_ne!(leader.target(), first);
    for step in 0..5 {
        let request = leader.plan_request();
        let parts = vec![
            mpc_rollouts(&model, &request, 60, 4, true, step).unwrap(),
            mpc_rollouts(&model, &request, 40, 4, true, step + 100).unwrap(),
        ];
        leader.apply_rollouts(shares(&parts)).unwrap();
        page.sync(&leader.plan_request(), leader.reached(), leader.resets(), shares(&parts)).unwrap();
        assert_eq!(page.plan_request(), leader.plan_request(), "step {step}");
        assert_eq!(page.target(), leader.target());
    }
    assert_eq!(page.steps(), 5.0);
    let start = MpcTargetCell::new(&model, &clips, 3).unwrap().root();
    assert_ne!(leader.root(), start, "the character never moved");
}

#[wasm_bindgen_test]
fn malformed_worker_messages_are_errors() {
    let (model, clips) = load();
    let mut cell = MpcTargetCell::new(&model, &clips, 1).unwrap();
    let request = cell.plan_request();
    assert!(mpc_rollouts(&model, &request[1..], 10, 4, false, 0).is_err(), "a short state");
    assert!(mpc_rollouts(&model, &request, 10, 0, false, 0).is_err(), "no steps");
    assert!(mpc_rollouts(&model, &request, 0, 4, false, 0).is_err(), "no rollouts");
    let mut share = mpc_rollouts(&model, &request, 10, 4, false, 0).unwrap();
    share.pop();
    assert!(cell.apply_rollouts(shares(&[share.clone()])).is_err(), "a truncated share");
    assert!(cell.sync(&request[..request.len() - 1], 0, 0, shares(&[])).is_err(), "a short synced state");
    assert_eq!(cell.steps(), 0.0, "nothing was applied");
}

#[wasm_bindgen_test]
fn settings_are_clamped_to_the_sliders_ranges() {
    let (model, clips) = load();
    let mut mpc = MpcTargetCell::new(&model, &clips, 1).unwrap();
    assert_eq!((mpc.samples(), mpc.horizon()), (200, 4), "the paper's N and H");
    mpc.set_samples(100_000);
    mpc.set_horizon(0);
    assert_eq!((mpc.samples(), mpc.horizon()), (MpcTargetCell::max_samples(), 1));
    let mut walk = RandomWalkCell::new(&model, &clips, 1).unwrap();
    walk.set_count(1000);
    assert_eq!(walk.count(), RandomWalkCell::max_count());
}

const TARGET_POLICY: &[u8] = include_bytes!("../assets/target.safetensors");
const JOYSTICK_POLICY: &[u8] = include_bytes!("../assets/joystick.safetensors");

#[wasm_bindgen_test]
fn a_policy_for_another_task_is_an_error() {
    let (model, clips) = load();
    let target = PolicyFile::new(TARGET_POLICY).unwrap();
    let err = JoystickCell::new(&model, &clips, &target, 1).err().expect("a Target policy in the Joystick cell");
    let msg = format!("{:?}", wasm_bindgen::JsValue::from(err));
    assert!(msg.contains("target task"), "{msg}");
    assert!(PolicyFile::new(&TARGET_POLICY[..1000]).is_err(), "a truncated policy file");
}

#[wasm_bindgen_test]
fn joystick_commands_are_relative_to_the_view_and_clamped() {
    let (model, clips) = load();
    let mut cell = JoystickCell::new(&model, &clips, &PolicyFile::new(JOYSTICK_POLICY).unwrap(), 1).unwrap();
    let [lo, hi] = cell.speed_range()[..] else { panic!("a range of two speeds") };
    cell.set_command(1.0, 0.0, 1.5);
    let right = cell.direction();
    assert!((right - cell.view_heading(1.0, 0.0)).abs() < 1e-6, "{right}");
    assert_eq!(cell.desired_speed(), 1.5);
    // Orbiting the camera turns what "right" means; a stick at rest keeps the last direction.
    cell.orbit(200.0, 0.0);
    cell.set_command(0.05, 0.0, 99.0);
    assert_eq!(cell.direction(), right);
    assert_eq!(cell.desired_speed(), hi, "clamped to the trained range");
    cell.set_command(1.0, 0.0, 0.0);
    assert!((cell.direction() - right).abs() > 1.0, "{}", cell.direction());
    assert_eq!(cell.desired_speed(), lo);
    for _ in 0..30 {
        cell.step().unwrap();
    }
    assert_eq!(cell.steps(), 30.0);
}

#[wasm_bindgen_test]
fn target_cell_runs_one_or_both_policies_and_keeps_a_target_when_asked() {
    let (model, clips) = load();
    let policy = PolicyFile::new(TARGET_POLICY).unwrap();
    let mut cell = TargetPolicyCell::new(&model, &clips, &policy, "a", 1).unwrap();
    cell.add_policy(&policy, "b", 2).unwrap();
    assert_eq!(cell.shown_policies(), vec![0]);
    cell.set_mode(2);
    assert_eq!(cell.shown_policies(), vec![0, 1]);
    cell.set_mode(1);
    assert_eq!((cell.shown_policies(), cell.label(1)), (vec![1], "b".to_string()));
    cell.set_mode(0);
    cell.set_respawn(false);
    let first = cell.target_of(0);
    // The first target is 5.4 m away: reached within 10 s, and kept.
    for _ in 0..300 {
        cell.step().unwrap();
    }
    assert!(cell.reached(0) >= 1 && cell.seconds_per_target(0).is_some(), "{}", cell.reached(0));
    assert_eq!(cell.target_of(0), first, "the target stays where it was");
    assert!(cell.energy(0).unwrap() > 0.0 && cell.skate_over_mocap(0).unwrap() > 0.0);
}

/// A character whose pose stops being finite is put back on its feet where it stood, and counted.
#[wasm_bindgen_test]
fn a_diverged_character_is_reset_and_counted() {
    let (model, clips) = load();
    let mut cell = MpcTargetCell::new(&model, &clips, 1).unwrap();
    cell.set_samples(20);
    let mut state = cell.plan_request();
    state[5] = f32::NAN; // a joint position of the pose
    cell.sync(&state, 0, 0, shares(&[])).unwrap();
    let steps = cell.steps();
    cell.step();
    assert_eq!(cell.resets(), 1);
    assert!(cell.plan_request().iter().all(|v| v.is_finite()), "the reset pose is finite");
    assert_eq!(cell.steps(), steps + 1.0, "the step was taken");
}

/// The WebGPU planner's protocol (web/gpu.js) with this crate's decoder in the GPU's place: the
/// decoder inputs hold the latents `mpc_rollouts` draws from the same seed, and scoring the root
/// velocities decoded from them gives the share `mpc_rollouts` computes.
#[wasm_bindgen_test]
fn rollouts_decoded_elsewhere_score_as_the_planners_own() {
    use mvae::model::{Condition, MotionModel};
    let (model, clips) = load();
    let cell = MpcTargetCell::new(&model, &clips, 1).unwrap();
    let request = cell.plan_request();
    let core = MotionModel::from_bytes(MODEL).unwrap();
    let (n, h, f, zd) = (10, 3, core.frame_size(), core.latent_size());
    let inputs = mvae::web::mpc_decoder_inputs(&model, &request, n, h, 5).unwrap();
    assert_eq!(inputs.len(), f + h * n * zd);
    let mut cond = inputs[..f].to_vec();
    let mut velocities = Vec::new();
    for (step, z) in inputs[f..].chunks_exact(n * zd).enumerate() {
        let c = if step == 0 { Condition::Shared(&cond) } else { Condition::Rows(&cond) };
        let (next, _) = core.decode_slices(c, z, n);
        velocities.extend(next.chunks_exact(f).flat_map(|p| p[..3].to_vec()));
        cond = next;
    }
    let scored = mvae::web::mpc_score_rollouts(&model, &request, &inputs, &velocities, n, h).unwrap();
    let own = mpc_rollouts(&model, &request, n, h, false, 5).unwrap();
    assert_eq!(scored.len(), own.len());
    assert_eq!(scored[2 + n..2 + n + n * zd], own[2 + n..2 + n + n * zd], "the first latents");
    for (i, (a, b)) in scored.iter().zip(&own).enumerate() {
        assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "number {i}: {a} against {b}");
    }
    let spread = own[2..2 + n].iter().fold(f32::MIN, |m, s| m.max(*s)) - own[2..2 + n].iter().fold(f32::MAX, |m, s| m.min(*s));
    assert!(spread > 1e-3, "every rollout scored the same");
    assert!(mvae::web::mpc_score_rollouts(&model, &request, &inputs, &velocities[1..], n, h).is_err(), "velocities short by one");
    assert!(mvae::web::mpc_score_rollouts(&model, &request, &inputs[1..], &velocities, n, h).is_err(), "inputs short by one");
}

/// The playback cell's drop-in reader: what the page downloads plays back; a malformed, extreme or
/// foreign file is an error naming the file (and the line, where the reader found it), and the
/// clip that was playing stays.
#[wasm_bindgen_test]
fn the_playback_cell_plays_a_downloaded_take_and_refuses_bad_files_by_name() {
    let (model, clips) = load();
    let mut player = ClipPlayer::new(&model, &clips, 1).unwrap();
    let mut walk = RandomWalkCell::new(&model, &clips, 1).unwrap();
    for _ in 0..90 {
        walk.step();
    }
    let take = walk.bvh(10.0).unwrap();
    let said = player.load_bvh(&take, "walk.bvh").unwrap();
    assert!(said.starts_with("walk.bvh: 90 frames"), "{said}");
    assert_eq!(player.clip_name(), "walk.bvh");
    // The root 1e30 cm away in the first frame: finite, and nothing the model can start from.
    let motion = take.find("Frame Time:").map(|i| i + take[i..].find('\n').unwrap() + 1).unwrap();
    let far = format!("{}1e30 {}", &take[..motion], take[motion..].split_once(' ').unwrap().1);
    let message = |e: JsError| format!("{:?}", wasm_bindgen::JsValue::from(e));
    let bad = [
        ("truncated.bvh", take[..take.len() / 2].to_string(), "truncated.bvh:"),
        ("offset.bvh", take.replacen("OFFSET 0 0 0", "OFFSET 0 0 zero", 1), "offset.bvh:4:"),
        ("fast.bvh", take.replacen("Frame Time: 0.03", "Frame Time: 0.00000003", 1), "frame time"),
        ("long.bvh", take.replacen("Frame Time: 0.03", "Frame Time: 1000.03", 1), "10 minutes"),
        ("far.bvh", far, "cannot take"),
        ("skull.bvh", take.replace("JOINT Head\n", "JOINT Skull\n"), "Head"),
        ("empty.bvh", String::new(), "empty.bvh:"),
    ];
    for (name, text, expect) in bad {
        let e = message(player.load_bvh(&text, name).expect_err(name));
        assert!(e.contains(name) && e.contains(expect), "{name}: {e}");
        assert_eq!(player.clip_name(), "walk.bvh", "{name}: the clip playing stays");
        player.step();
    }
    walk.set_start_pose(&player.pose()).unwrap();
    assert!(walk.set_start_pose(&[f32::NAN; 3]).is_err());
}

/// Steps at 32 Hz (31.25 ms, exact in binary) read 32 steps/s from the first half second on; a
/// 0.6 s stall and then 16 steps read 16 in the second that holds them.
#[wasm_bindgen_test]
fn the_step_rate_counts_a_stall_inside_its_window() {
    let mut rate = StepRate::default();
    assert_eq!(rate.per_second(), 0.0);
    let step_ms = 31.25;
    for k in 0..17 {
        rate.record(k as f64 * step_ms);
    }
    assert_eq!(rate.per_second(), 32.0, "first half second");
    for k in 17..96 {
        rate.record(k as f64 * step_ms);
    }
    assert_eq!(rate.per_second(), 32.0, "steady");
    let stalled = 95.0 * step_ms + 600.0;
    for k in 0..16 {
        rate.record(stalled + k as f64 * step_ms);
    }
    assert_eq!(rate.per_second(), 16.0, "after a stall");
}
