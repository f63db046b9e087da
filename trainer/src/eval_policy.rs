//! `trainer eval-policy`: a policy's deterministic (mean-action) episodes against the paper's
//! measures: targets per minute and time to targets (Target, with the MPC as the baseline in the
//! same JSON), responsiveness to new directions (Joystick, Table 2), and for every task the foot
//! skate (Table 1) with its ratio to the mocap's, the energy E and diverged characters.

use crate::train_policy::{AnyTask, TaskName, TaskOptions};
use anyhow::{Context, Result};
use glam::Vec2;
use mvae::controller::hierarchy::LowLevel;
use mvae::controller::mpc::{best, rollouts, Plan};
use mvae::controller::policy::Policy;
use mvae::controller::random_latents;
use mvae::dataset::Dataset;
use mvae::env::{Envs, Step, ACTION_SCALE};
use mvae::foot_skate::{mean_skate_cm, Feet, FootStep, SKATE_HEIGHT};
use mvae::model::MotionModel;
use mvae::task::joystick::SPEED_FRAMES;
use mvae::task::path::Path;
use mvae::task::{energy, Joystick, Maze, PathFollower, Target, Task, TimedTarget, FOOT, FPS};
use rand::rngs::SmallRng;
use rand::SeedableRng;
use serde_json::{json, Value};
use std::path::PathBuf;

/// Command-line arguments of `trainer eval-policy`.
#[derive(clap::Args)]
pub struct EvalPolicyArgs {
    #[arg(long, value_enum)]
    pub task: TaskName,
    /// The Maze's low-level controller (a Target policy).
    #[arg(long, default_value = "assets/target.safetensors")]
    pub low_level: PathBuf,
    #[arg(long)]
    pub policy: PathBuf,
    #[arg(long, default_value = "assets/mvae.safetensors")]
    pub mvae: PathBuf,
    /// Start poses: any frame of this dataset.
    #[arg(long)]
    pub dataset: PathBuf,
    /// Episodes (1200 frames, the Maze's 1500), run side by side; the Path's on each path.
    #[arg(long, default_value_t = 100, value_parser = crate::flags::count_to(crate::flags::MAX_CHARACTERS))]
    pub episodes: usize,
    /// Episodes of the MPC baseline (Target tasks; each control step plans 200 × 4 rollouts): 100
    /// keep its targets per minute's standard error under 10 % (both are reported; 50 gave 12 % on
    /// the motion-range decoder).
    #[arg(long, default_value_t = 100, value_parser = crate::flags::count_to(crate::flags::MAX_CHARACTERS))]
    pub mpc_episodes: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print JSON only.
    #[arg(long)]
    pub json: bool,
}

/// The Path follower's running pace (m/s, mean over the lap): the figure 8 at 1.61 × its pace.
const RUNNING_PACE: f32 = 2.5;

/// A target is timed from when it appears to when it is reached.
const TARGET_TIME_LIMIT_S: f32 = 30.0;
/// A new direction is met when the facing is within this of it (the paper's Table 2).
const ON_HEADING: f32 = 5.0;

/// Measures every task shares, gathered over the episodes.
#[derive(Default)]
struct Common {
    feet: Vec<FootStep>,
    energy: f64,
    frames: usize,
    diverged: usize,
}

/// What every run of one evaluation shares: the decoder, the start poses, the foot measure and
/// the seed of the characters' starts.
struct Scene<'a> {
    model: &'a MotionModel,
    data: &'a Dataset,
    feet: &'a Feet,
    seed: u64,
}

/// Run `episodes` characters for one episode (through `low_level` if there is one); `act` gives
/// the actions for the observations and `watch` sees each step (after it) with the tasks as they
/// were before it.
fn run<T: Task>(
    scene: &Scene,
    task: T,
    low_level: Option<LowLevel>,
    episodes: usize,
    mut act: impl FnMut(&Envs<T>, &[f32]) -> Vec<f32>,
    mut watch: impl FnMut(&[T], &Envs<T>, &Step),
) -> Common {
    let Scene { model, data, feet, seed } = *scene;
    let mut envs = Envs::new(model, data, task, low_level, episodes, seed);
    let layout = model.info.layout;
    let mut c = Common::default();
    let mut obs = Vec::new();
    let joints = |e: &Envs<T>| (0..e.len()).map(|i| e.chars.roots[i].world_joints(&layout, e.chars.pose(i))).collect::<Vec<_>>();
    let mut before = joints(&envs);
    for _ in 0..T::EPISODE_FRAMES {
        envs.observe(&mut obs);
        let a = act(&envs, &obs);
        let tasks = envs.tasks.clone();
        let s = envs.step(model, data, &a);
        let after = joints(&envs);
        for i in 0..envs.len() {
            // An ended episode's character was moved to a new start: no step of its feet to measure.
            if s.terminal[i] {
                continue;
            }
            c.feet.extend(feet.steps(&before[i], &after[i]));
            c.energy += energy(envs.chars.pose(i), &layout) as f64;
            c.frames += 1;
        }
        watch(&tasks, &envs, &s);
        before = after;
    }
    c.diverged = envs.diverged;
    c
}

fn common_json(c: &Common, mocap_skate: f64) -> Value {
    let skate = mean_skate_cm(&c.feet, SKATE_HEIGHT);
    json!({
        "foot_skate_cm_per_frame": skate,
        "foot_skate_over_mocap": skate / mocap_skate,
        "mean_energy": c.energy / c.frames.max(1) as f64,
        "diverged": c.diverged,
    })
}

/// A character has stalled when it moves slower than this (m/s) ...
const STALL_SPEED: f32 = 0.2;
/// ... for this long (s) ...
const STALL_SECONDS: f32 = 5.0;
/// ... while at least this far from its target (m).
const STALL_DISTANCE: f32 = 2.0;

/// Per target: when it appeared and how far it was; reached ones with their time (s); per
/// character, how long it has been stalled.
#[derive(Default)]
struct Targets {
    open: Vec<(usize, f32)>,
    reached: Vec<(f32, f32)>,
    /// Targets still open at the end after more than the time limit.
    missed: usize,
    frame: usize,
    /// Per character: its root after the last step and the frames it has been stalled so far.
    last: Vec<(Vec2, usize)>,
    /// Stalls of [`STALL_SECONDS`] (one per stretch) and the characters that had one.
    stalls: usize,
    stalled: Vec<bool>,
    /// Targets reached per character: the spread of the rate between episodes.
    reached_by: Vec<usize>,
}

impl Targets {
    fn watch(&mut self, before: &[&Target], after: &[&Target], roots: &[mvae::character::Root], s: &Step) {
        if self.open.is_empty() {
            self.open = before.iter().zip(roots).map(|(t, r)| (0, t.distance(r))).collect();
            self.last = roots.iter().map(|r| (r.position, 0)).collect();
            self.stalled = vec![false; roots.len()];
            self.reached_by = vec![0; roots.len()];
        }
        self.frame += 1;
        let stall_frames = (STALL_SECONDS * FPS) as usize;
        for i in 0..after.len() {
            let (prev, slow) = self.last[i];
            let speed = (roots[i].position - prev).length() * FPS;
            let stuck = !s.terminal[i] && speed < STALL_SPEED && after[i].distance(&roots[i]) >= STALL_DISTANCE;
            let slow = if stuck { slow + 1 } else { 0 };
            if slow == stall_frames {
                self.stalls += 1;
                self.stalled[i] = true;
            }
            self.last[i] = (roots[i].position, slow);
            let new_target = s.diverged[i] || after[i].reached_count != before[i].reached_count || after[i].target != before[i].target;
            if after[i].reached_count > before[i].reached_count && !s.diverged[i] {
                let (start, d) = self.open[i];
                self.reached.push(((self.frame - start) as f32 / FPS, d));
                self.reached_by[i] += 1;
            }
            if new_target {
                self.open[i] = (self.frame, after[i].distance(&roots[i]));
            }
        }
    }

    fn json(&mut self, episodes: usize) -> Value {
        let limit = (TARGET_TIME_LIMIT_S * FPS) as usize;
        self.missed = self.open.iter().filter(|(start, _)| self.frame - start > limit).count();
        let minutes = episodes as f32 * self.frame as f32 / FPS / 60.0;
        let within = self.reached.iter().filter(|(t, _)| *t <= TARGET_TIME_LIMIT_S).count();
        let judged = self.reached.len() + self.missed;
        let per_m: Vec<f32> = self.reached.iter().filter(|(_, d)| *d > 1.0).map(|(t, d)| t / d).collect();
        let per_episode: Vec<f64> = self.reached_by.iter().map(|&n| n as f64 * episodes as f64 / minutes as f64).collect();
        let rate_se = crate::eval::mean_and_se(&per_episode).1;
        let open_s: Vec<f32> = self.open.iter().map(|(start, _)| (self.frame - start) as f32 / FPS).collect();
        json!({
            "targets_reached": self.reached.len(),
            "targets_per_minute": self.reached.len() as f32 / minutes,
            "targets_per_minute_standard_error": rate_se,
            // Targets every episode ended with, and how long they had been open (s).
            "targets_open_at_end": open_s.len(),
            "targets_open_at_end_mean_seconds": open_s.iter().sum::<f32>() / open_s.len().max(1) as f32,
            "stall_definition": format!("slower than {STALL_SPEED} m/s for {STALL_SECONDS} s while {STALL_DISTANCE} m or more from the target"),
            "stalls": self.stalls,
            "characters_stalled": self.stalled.iter().filter(|s| **s).count(),
            "reached_within_30_s": within as f64 / judged.max(1) as f64,
            "targets_judged": judged,
            "seconds_per_metre": if per_m.is_empty() { Value::Null } else { json!(per_m.iter().sum::<f32>() / per_m.len() as f32) },
        })
    }
}

pub fn run_command(args: EvalPolicyArgs) -> Result<()> {
    let read = |p: &PathBuf| std::fs::read(p).with_context(|| format!("reading {}", p.display()));
    let (model, data) = crate::io::load_model_and_data(&args.mvae, &args.dataset)?;
    let policy = Policy::from_bytes(&read(&args.policy)?).with_context(|| format!("loading {}", args.policy.display()))?;
    // Evaluated at fixed paces (below), whatever range the Path trained at.
    let options = TaskOptions { path_rates: None, ..TaskOptions::of_record(policy.training.as_ref()) };
    let t0 = std::time::Instant::now();
    let feet = Feet::of(&data);
    let scene = Scene { model: &model, data: &data, feet: &feet, seed: args.seed };
    let mocap_skate = feet.mocap_skate_cm;
    let mut report = json!({
        "task": args.task.name(),
        "policy": args.policy.display().to_string(),
        "episodes": args.episodes,
        "mocap_foot_skate_cm_per_frame": mocap_skate,
        "training": policy.training,
    });
    let task = AnyTask::parse(args.task, &options, &args.low_level, &model)?;
    // Before any episode runs: a policy for another task, or of other widths, is an error naming it.
    let (features, action) = task.observation_and_action(&model);
    policy.info.check(args.task.name(), features, action, &model).with_context(|| format!("{}", args.policy.display()))?;
    let episodes = args.episodes;
    let (frames, results) = match task {
        AnyTask::Target(t) => (Target::EPISODE_FRAMES, target_results(&scene, t, &policy, &args)),
        AnyTask::TimedTarget(t) => {
            let mut targets = Targets::default();
            let c = run(&scene, t, None, episodes, mean_actions(&policy, episodes), |before, e, s| {
                let b: Vec<&Target> = before.iter().map(|t| &t.target).collect();
                let a: Vec<&Target> = e.tasks.iter().map(|t| &t.target).collect();
                targets.watch(&b, &a, &e.chars.roots, s);
            });
            let result = merge(common_json(&c, mocap_skate), targets.json(episodes));
            (TimedTarget::EPISODE_FRAMES, json!({ "policy_result": result }))
        }
        AnyTask::Joystick(t) => {
            let mut j = JoystickMeasures::default();
            let c = run(&scene, t, None, episodes, mean_actions(&policy, episodes), |before, e, s| j.watch(before, e, s));
            let result = merge(common_json(&c, mocap_skate), j.json());
            (Joystick::EPISODE_FRAMES, json!({ "policy_result": result }))
        }
        AnyTask::Path(t) => (PathFollower::EPISODE_FRAMES, path_results(&scene, t, &policy, episodes)),
        AnyTask::Maze(t, low) => (Maze::EPISODE_FRAMES, maze_results(&scene, t, low, &policy, &args)),
    };
    report["frames_per_episode"] = json!(frames);
    let report = merge(report, results);
    println!("{}", serde_json::to_string_pretty(&report)?);
    if !args.json {
        eprintln!("evaluated in {:.1} s", t0.elapsed().as_secs_f32());
    }
    Ok(())
}

/// `a / b` where both are numbers and `b` is positive; null where there is nothing to compare with.
fn ratio(a: &Value, b: &Value) -> Value {
    match (a.as_f64(), b.as_f64()) {
        (Some(a), Some(b)) if b > 0.0 => json!(a / b),
        _ => Value::Null,
    }
}

/// The Target policy, and the paper's MPC from the same starts on `--mpc-episodes`.
fn target_results(scene: &Scene, t: Target, policy: &Policy, args: &EvalPolicyArgs) -> Value {
    let policy_result = target_eval(scene, t.clone(), args.episodes, mean_actions(policy, args.episodes));
    let mpc = |e: &Envs<Target>, _: &[f32]| mpc_actions(scene.model, e, args.seed);
    let mpc_result = target_eval(scene, t, args.mpc_episodes, mpc);
    let over = ratio(&policy_result["targets_per_minute"], &mpc_result["targets_per_minute"]);
    json!({ "policy_result": policy_result, "mpc_result": mpc_result, "policy_over_mpc_targets_per_minute": over })
}

/// The Path follower on the trained figure 8, then on two paths it never saw at the same pace (a
/// circle and a figure 8 of half the size), then on the figure 8 at a running pace.
fn path_results(scene: &Scene, t: PathFollower, policy: &Policy, episodes: usize) -> Value {
    let lap = t.path.len();
    let running = RUNNING_PACE / t.path.mean_speed();
    let paths = [
        ("figure_8", (*t.path).clone(), 1.0),
        ("circle_25_ft", Path::circle(25.0 * FOOT, t.path.mean_speed()), 1.0),
        ("figure_8_25_ft", Path::figure_eight(25.0 * FOOT, lap / 2), 1.0),
        ("figure_8_at_2_5_m_per_s", (*t.path).clone(), running),
    ];
    let mut results = json!({});
    for (name, path, rate) in paths {
        let task = PathFollower { path: path.into(), rate, ..t.clone() };
        let mut m = PathMeasures::default();
        let c = run(scene, task, None, episodes, mean_actions(policy, episodes), |before, e, s| m.watch(before, e, s));
        results[name] = merge(common_json(&c, scene.feet.mocap_skate_cm), m.json());
    }
    json!({ "policy_result": results })
}

/// The Maze policy through its low level, and the paper's random walk (z ~ N(0, I)) in the same
/// maze from the same starts.
fn maze_results(scene: &Scene, t: Maze, low: LowLevel, policy: &Policy, args: &EvalPolicyArgs) -> Value {
    let skate = scene.feet.mocap_skate_cm;
    let mut m = MazeMeasures::default();
    let c = run(scene, t.clone(), Some(low), args.episodes, mean_actions(policy, args.episodes), |before, e, s| m.watch(before, e, s));
    let policy_result = merge(common_json(&c, skate), m.json(&t));
    let mut rng = SmallRng::seed_from_u64(args.seed);
    let z = scene.model.latent_size();
    let random = |e: &Envs<Maze>, _: &[f32]| random_latents(&mut rng, e.len() * z).iter().map(|z| z / ACTION_SCALE).collect();
    let mut r = MazeMeasures::default();
    let c = run(scene, t.clone(), None, args.episodes, random, |before, e, s| r.watch(before, e, s));
    let random_result = merge(common_json(&c, skate), r.json(&t));
    let over = ratio(&policy_result["sectors_per_episode"], &random_result["sectors_per_episode"]);
    json!({ "policy_result": policy_result, "random_walk_result": random_result, "policy_over_random_walk_sectors": over })
}

/// The policy's mean actions (candle, as the page runs it).
fn mean_actions<'a, T: Task>(policy: &'a Policy, n: usize) -> impl FnMut(&Envs<T>, &[f32]) -> Vec<f32> + 'a {
    move |_, obs| policy.act(obs, n).expect("policy forward on finite observations")
}

fn merge(mut a: Value, b: Value) -> Value {
    if let (Some(a), Some(b)) = (a.as_object_mut(), b.as_object()) {
        a.extend(b.clone());
    }
    a
}

fn target_eval(scene: &Scene, task: Target, episodes: usize, act: impl FnMut(&Envs<Target>, &[f32]) -> Vec<f32>) -> Value {
    let mut targets = Targets::default();
    let c = run(scene, task, None, episodes, act, |before, e, s| {
        let b: Vec<&Target> = before.iter().collect();
        let a: Vec<&Target> = e.tasks.iter().collect();
        targets.watch(&b, &a, &e.chars.roots, s);
    });
    merge(common_json(&c, scene.feet.mocap_skate_cm), targets.json(episodes))
}

/// The paper's MPC (N = 200, H = 4) as actions: the best rollout's first latent over 4. Each
/// character plans with its own random numbers (from the seed, its index and its position), so
/// the characters are split over the cores without changing the result.
fn mpc_actions(model: &MotionModel, e: &Envs<Target>, seed: u64) -> Vec<f32> {
    let z = model.latent_size();
    let plan = |i: usize| -> Vec<f32> {
        let p = e.chars.roots[i].position;
        let mut rng = SmallRng::seed_from_u64(
            seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ ((p.x.to_bits() as u64) << 32 | p.y.to_bits() as u64),
        );
        let r = rollouts(model, e.chars.pose(i), e.chars.roots[i], &e.tasks[i], Plan::default(), &mut rng);
        best([&r], z).map_or(vec![0.0; z], |(_, z)| z).into_iter().map(|z| z / ACTION_SCALE).collect()
    };
    let chunk = e.len().div_ceil(crate::train::cores()).max(1);
    let chunks: Vec<Vec<f32>> = std::thread::scope(|s| {
        let handles: Vec<_> =
            (0..e.len()).step_by(chunk).map(|lo| s.spawn(move || (lo..(lo + chunk).min(e.len())).flat_map(plan).collect())).collect();
        handles.into_iter().map(|h| h.join().expect("an MPC planning thread panicked")).collect()
    });
    chunks.concat()
}

/// One new direction: the frames it took to meet (or, never met, all it had), its side and the
/// speed asked meanwhile.
#[derive(Clone, Copy)]
struct Turn {
    frames: usize,
    left: bool,
    asked_speed: f32,
    met: bool,
}

/// Responsiveness to new directions (the paper's Table 2) and tracking errors.
#[derive(Default)]
struct JoystickMeasures {
    /// Per character: the new direction not met yet.
    pending: Vec<Option<Turn>>,
    /// New directions met, or not before the next one came; those the episode's end cut short are left out.
    turns: Vec<Turn>,
    angle_error: f64,
    speed_error: f64,
    frames: usize,
    /// New directions asked (each is met, or not before the next one comes).
    changes: usize,
    /// Per bin of asked speed ([`SPEED_BIN`] m/s wide): the sum of actual speeds and frames.
    speed_bins: Vec<(f64, usize)>,
    /// The same over the frames at least [`STEADY_AFTER_S`] after the speed was last asked.
    steady_bins: Vec<(f64, usize)>,
}

/// Width of the asked-speed bins the actual speed is reported in (m/s).
const SPEED_BIN: f32 = 0.5;
/// The steady speed is measured this long after a new speed (s): the time to reach it is not counted.
const STEADY_AFTER_S: f32 = 2.0;

/// Add `v` to the bin of `asked` in `bins` (grown as needed).
fn add_to_bin(bins: &mut Vec<(f64, usize)>, asked: f32, v: f32) {
    let bin = (asked / SPEED_BIN) as usize;
    if bins.len() <= bin {
        bins.resize(bin + 1, (0.0, 0));
    }
    bins[bin].0 += v as f64;
    bins[bin].1 += 1;
}

/// Mean actual speed per bin of asked speed, with the bin's range and frames.
fn bins_json(bins: &[(f64, usize)]) -> Value {
    let rows = bins.iter().enumerate().filter(|(_, b)| b.1 > 0).map(|(k, b)| {
        json!({ "asked_m_per_s": [k as f32 * SPEED_BIN, (k + 1) as f32 * SPEED_BIN], "mean_m_per_s": b.0 / b.1 as f64, "frames": b.1 })
    });
    json!(rows.collect::<Vec<_>>())
}

impl JoystickMeasures {
    fn watch(&mut self, before: &[Joystick], e: &Envs<Joystick>, s: &Step) {
        self.pending.resize(e.len(), None);
        for (i, before) in before.iter().enumerate() {
            let (t, root) = (&e.tasks[i], &e.chars.roots[i]);
            if s.diverged[i] {
                self.pending[i] = None;
                continue;
            }
            let rel = t.relative_angle(root);
            self.angle_error += rel.abs().to_degrees() as f64;
            let v = Vec2::new(e.chars.pose(i)[0], e.chars.pose(i)[1]).length() * FPS;
            self.speed_error += (v - before.speed).abs() as f64;
            self.frames += 1;
            add_to_bin(&mut self.speed_bins, before.speed, v);
            if (before.frame % SPEED_FRAMES) as f32 >= STEADY_AFTER_S * FPS {
                add_to_bin(&mut self.steady_bins, before.speed, v);
            }
            if let Some(turn) = self.pending[i].as_mut() {
                turn.frames += 1;
                if rel.abs() < ON_HEADING.to_radians() {
                    self.turns.push(Turn { met: true, ..*turn });
                    self.pending[i] = None;
                }
            }
            if t.direction != before.direction {
                // A direction still not met when the next one comes counts at its whole window.
                self.turns.extend(self.pending[i].take());
                self.pending[i] = Some(Turn { frames: 0, left: rel > 0.0, asked_speed: t.speed, met: false });
                self.changes += 1;
            }
        }
    }

    fn json(&self) -> Value {
        let mean = |keep: &dyn Fn(&Turn) -> bool| {
            let v: Vec<f32> = self.turns.iter().filter(|t| keep(t)).map(|t| t.frames as f32 / FPS).collect();
            json!({"seconds": v.iter().sum::<f32>() / v.len().max(1) as f32, "changes": v.len()})
        };
        let met = self.turns.iter().filter(|t| t.met).count();
        // Per bin of the speed asked while turning: the share met and the mean time, never-met ones counted.
        let mut by_speed: Vec<(usize, usize, f32)> = Vec::new();
        for t in &self.turns {
            let bin = (t.asked_speed / SPEED_BIN) as usize;
            if by_speed.len() <= bin {
                by_speed.resize(bin + 1, (0, 0, 0.0));
            }
            by_speed[bin].0 += 1;
            by_speed[bin].1 += usize::from(t.met);
            by_speed[bin].2 += t.frames as f32 / FPS;
        }
        let by_speed: Vec<Value> = by_speed
            .iter()
            .enumerate()
            .filter(|(_, b)| b.0 > 0)
            .map(|(k, b)| {
                json!({
                    "asked_m_per_s": [k as f32 * SPEED_BIN, (k + 1) as f32 * SPEED_BIN],
                    "changes": b.0,
                    "met": b.1 as f64 / b.0 as f64,
                    "seconds_counting_unmet": b.2 / b.0 as f32,
                })
            })
            .collect();
        json!({
            // Of the directions met before the next one came (DIRECTION_FRAMES later).
            "seconds_to_new_direction": mean(&|t| t.met),
            "new_directions_met": met as f64 / self.changes.max(1) as f64,
            "seconds_to_new_direction_left": mean(&|t| t.met && t.left),
            "seconds_to_new_direction_right": mean(&|t| t.met && !t.left),
            // The paper's mean over every new direction: one never met counts at its whole window;
            // directions the episode's end cut short are left out.
            "seconds_to_new_direction_counting_unmet": mean(&|_| true),
            "seconds_to_new_direction_counting_unmet_left": mean(&|t| t.left),
            "seconds_to_new_direction_counting_unmet_right": mean(&|t| !t.left),
            "new_directions_by_asked_speed": by_speed,
            "new_directions_unmet": self.turns.len() - met,
            "mean_abs_direction_error_deg": self.angle_error / self.frames.max(1) as f64,
            "mean_abs_speed_error_m_per_s": self.speed_error / self.frames.max(1) as f64,
            // What the character does at each asked speed: the decoder sets the reachable range.
            "mean_speed_by_asked_speed": bins_json(&self.speed_bins),
            "steady_speed_after_s": STEADY_AFTER_S,
            "steady_speed_by_asked_speed": bins_json(&self.steady_bins),
        })
    }
}

/// Distance to the moving target (Table 1's Path column and the paper's Figure 9).
#[derive(Default)]
struct PathMeasures {
    /// Per frame and character: the distance to the frame's target after the step, metres.
    distances: Vec<f32>,
}

impl PathMeasures {
    fn watch(&mut self, before: &[PathFollower], e: &Envs<PathFollower>, s: &Step) {
        for (i, before) in before.iter().enumerate() {
            if !s.terminal[i] {
                self.distances.push(before.distance(&e.chars.roots[i]));
            }
        }
    }

    fn json(&mut self) -> Value {
        self.distances.sort_by(f32::total_cmp);
        let n = self.distances.len().max(1);
        let within = self.distances.iter().filter(|&&d| d < 2.0 * FOOT).count();
        json!({
            "mean_distance_ft": self.distances.iter().sum::<f32>() / FOOT / n as f32,
            "p95_distance_ft": self.distances.get(n * 95 / 100).copied().unwrap_or(f32::NAN) / FOOT,
            "frames_within_2_ft": within as f64 / n as f64,
        })
    }
}

/// Exploration per episode, counted up to each character's first episode's end.
#[derive(Default)]
struct MazeMeasures {
    /// Per character: frames so far, or `None` once its first episode ended.
    running: Vec<Option<usize>>,
    /// Per finished episode: sectors visited, frames, whether a wall ended it.
    episodes: Vec<(usize, usize, bool)>,
}

impl MazeMeasures {
    fn watch(&mut self, before: &[Maze], e: &Envs<Maze>, s: &Step) {
        if self.running.is_empty() {
            self.running = vec![Some(0); e.len()];
        }
        for (i, before) in before.iter().enumerate() {
            let Some(frames) = self.running[i].as_mut() else { continue };
            *frames += 1;
            if s.terminal[i] {
                // The task was reset; the step's own new sector (if any) is not counted.
                self.episodes.push((before.visits(), *frames, !s.diverged[i]));
                self.running[i] = None;
            } else if *frames == Maze::EPISODE_FRAMES {
                self.episodes.push((e.tasks[i].visits(), *frames, false));
                self.running[i] = None;
            }
        }
    }

    fn json(&self, maze: &Maze) -> Value {
        let n = self.episodes.len().max(1) as f64;
        let mut sectors: Vec<usize> = self.episodes.iter().map(|e| e.0).collect();
        sectors.sort();
        json!({
            "sectors_per_episode": sectors.iter().sum::<usize>() as f64 / n,
            "p5_sectors_per_episode": sectors.get(sectors.len() * 5 / 100).copied(),
            "sectors": maze.visited.len(),
            "episodes_ended_by_a_wall": self.episodes.iter().filter(|e| e.2).count() as f64 / n,
            // Starts are only 2 ft clear of the walls: some end before anything could turn.
            "episodes_ended_by_a_wall_within_2_s": self.episodes.iter().filter(|e| e.2 && e.1 <= 2 * FPS as usize).count() as f64 / n,
            "mean_episode_seconds": self.episodes.iter().map(|e| e.1).sum::<usize>() as f64 / n / FPS as f64,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mvae::character::Root;

    #[test]
    fn stalls_are_slow_stretches_far_from_the_target() {
        // Three characters for 7 s: one standing 3 m from its target, one walking 1 m/s from 3 m
        // away, one standing 1 m from it. Only the first stalls, once, after 5 s.
        let target = |x: f32| Target { target: Vec2::new(x, 0.0), ..Target::default() };
        let tasks = [target(3.0), target(-50.0), target(1.0)];
        let (mut t, frames) = (Targets::default(), (7.0 * FPS) as usize);
        let step = Step { rewards: vec![0.0; 3], diverged: vec![false; 3], terminal: vec![false; 3] };
        for f in 0..frames {
            let roots = [Root::new(Vec2::ZERO, 0.0), Root::new(Vec2::new(-(f as f32 + 1.0) / FPS, 0.0), 0.0), Root::new(Vec2::ZERO, 0.0)];
            let b: Vec<&Target> = tasks.iter().collect();
            t.watch(&b, &b, &roots, &step);
        }
        let j = t.json(3);
        assert_eq!((j["stalls"].as_u64(), j["characters_stalled"].as_u64()), (Some(1), Some(1)), "{j}");
        // Nothing was reached: every target is still open at the end, for the whole 7 s.
        assert_eq!(j["targets_open_at_end"].as_u64(), Some(3));
        assert!((j["targets_open_at_end_mean_seconds"].as_f64().unwrap() - 7.0).abs() < 1e-3, "{j}");
        assert_eq!(j["targets_reached"].as_u64(), Some(0));
    }
}
