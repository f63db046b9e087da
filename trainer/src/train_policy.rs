//! `trainer train-policy`: PPO on one task with a frozen decoder, with a progress bar, a CSV log,
//! a learning-curve plot, an atomic checkpoint after every update and `--resume`.

use crate::io::{append_log_row, read_log, write_atomic, LogRow};
use crate::ppo::{Ppo, PpoConfig, UpdateStats};
use crate::train::{DatasetId, RunFiles};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use mvae::controller::hierarchy::LowLevel;
use mvae::controller::policy::Policy;
use mvae::controller::policy::{PolicyConfig, PolicyInfo};
use mvae::dataset::Dataset;
use mvae::env::{action_size, Envs};
use mvae::model::MotionModel;
use mvae::task::{Joystick, Maze, PathFollower, Target, Task, TimedTarget};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Command-line arguments of `trainer train-policy`.
#[derive(clap::Args)]
pub struct TrainPolicyArgs {
    #[arg(long, value_enum)]
    pub task: TaskName,
    /// The Maze's low-level controller: a Target policy for the same decoder.
    #[arg(long, default_value = "assets/target.safetensors")]
    pub low_level: PathBuf,
    /// The decoder (the page's file; the policy records its hash).
    #[arg(long, default_value = "assets/mvae.safetensors")]
    pub mvae: PathBuf,
    #[command(flatten)]
    pub files: RunFiles,
    /// Stop after this many simulated frames (the paper: 1e8).
    #[arg(long, default_value_t = 20_000_000, value_parser = clap::value_parser!(u64).range(1..=10_000_000_000))]
    pub frames: u64,
    /// Train within this many minutes: this run's training time (collection + update, summed over its
    /// log, so a resumed run counts its earlier sessions) plus one more update, timed as the last one
    /// was, must fit in it, or the run stops.
    #[arg(long, value_parser = crate::flags::minutes)]
    pub minutes: Option<f64>,
    /// Weight of the energy penalty of the Target tasks (0: the policy "without" it, Figure 7);
    /// the Path follower's is 0.75 × it, as in the authors' code.
    #[arg(long, default_value_t = TaskOptions::default().energy_weight, value_parser = crate::flags::non_negative)]
    pub energy_weight: f32,
    /// What touching a wall costs the Maze runner (its sectors earn 0.5 each).
    #[arg(long, default_value_t = TaskOptions::default().wall_penalty, value_parser = crate::flags::non_negative)]
    pub wall_penalty: f32,
    /// The Joystick reward's cost of a speed error per m/s (default: the authors' ft/frame, 0.109;
    /// 1.0 is m/s).
    #[arg(long, default_value_t = TaskOptions::default().speed_weight, value_parser = crate::flags::non_negative)]
    pub speed_weight: f32,
    /// The Path follower's paces: each episode's rate along the path (1: the figure 8 at 1.55 m/s)
    /// drawn from LO,HI (default: 1).
    #[arg(long, value_delimiter = ',', value_parser = crate::flags::positive)]
    pub path_rates: Option<Vec<f32>>,
    #[arg(long, default_value_t = 100, value_parser = crate::flags::count_to(crate::flags::MAX_CHARACTERS))]
    pub envs: usize,
    #[arg(long, default_value_t = 10, value_parser = crate::flags::count())]
    pub epochs: usize,
    #[arg(long, default_value_t = 1000, value_parser = crate::flags::count())]
    pub minibatch: usize,
    /// Initial learning rate, decayed by 0.99 per update to --lr-min.
    #[arg(long, default_value_t = 3e-5, value_parser = crate::flags::unit)]
    pub lr: f32,
    #[arg(long, default_value_t = 1e-5, value_parser = crate::flags::unit)]
    pub lr_min: f32,
    /// Discount per frame (the paper: 0.99, a horizon of about 3 s).
    #[arg(long, default_value_t = 0.99, value_parser = crate::flags::unit)]
    pub gamma: f32,
    /// Hidden layer widths of the actor and the critic.
    #[arg(long, default_value = "256,256", value_delimiter = ',', value_parser = crate::flags::count_to(crate::flags::MAX_WIDTH))]
    pub hidden: Vec<usize>,
    #[arg(long, default_value_t = 16)]
    pub seed: u64,
    /// Continue from the checkpoint at --out.
    #[arg(long)]
    pub resume: bool,
    /// Start from this policy file's parameters (its widths; Adam and the schedule afresh) rather
    /// than a random init: fine-tuning after a task change, or training on past a shipped policy.
    #[arg(long, conflicts_with = "resume")]
    pub init: Option<PathBuf>,
}

/// How a policy was trained, in its files.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PolicyRecord {
    pub task: String,
    pub energy_weight: Option<f32>,
    /// The Maze's wall penalty (older Maze files: [`Maze::WALL_PENALTY`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_penalty: Option<f32>,
    /// The Joystick's speed weight per m/s (older Joystick files: the authors' ft/frame).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_weight: Option<f32>,
    /// The Path follower's range of paces, if it trained at several.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_rates: Option<(f32, f32)>,
    pub ppo: PpoConfig,
    pub updates: usize,
    pub frames: u64,
    pub last: UpdateStats,
    pub dataset: DatasetId,
    pub commit: String,
    /// The training record of the policy this run started from (`--init`), if any: its frames
    /// come before these.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<serde_json::Value>,
}

/// The tasks, by their names on the command line and in policy files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TaskName {
    Target,
    TimedTarget,
    Joystick,
    Path,
    Maze,
}

impl TaskName {
    /// The task's name in policy files ([`Task::NAME`]), the same as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Target => Target::NAME,
            Self::TimedTarget => TimedTarget::NAME,
            Self::Joystick => Joystick::NAME,
            Self::Path => PathFollower::NAME,
            Self::Maze => Maze::NAME,
        }
    }
}

/// The options of the tasks that have them: reward weights, the Path's paces. The defaults are
/// the tasks' own.
#[derive(Clone, Copy, Debug)]
pub struct TaskOptions {
    pub energy_weight: f32,
    pub wall_penalty: f32,
    pub speed_weight: f32,
    pub path_rates: Option<(f32, f32)>,
}

impl Default for TaskOptions {
    fn default() -> Self {
        Self {
            energy_weight: Target::default().energy_weight,
            wall_penalty: Maze::WALL_PENALTY,
            speed_weight: Joystick::default().speed_weight,
            path_rates: None,
        }
    }
}

impl TaskOptions {
    /// The options `task` uses, as its policy file records them (the others `None`).
    fn recorded(&self, task: TaskName) -> Recorded {
        let energy = Some(self.energy_weight);
        match task {
            TaskName::Target | TaskName::TimedTarget => Recorded { energy_weight: energy, ..Recorded::default() },
            TaskName::Path => Recorded { energy_weight: energy, path_rates: self.path_rates, ..Recorded::default() },
            TaskName::Joystick => Recorded { speed_weight: Some(self.speed_weight), ..Recorded::default() },
            TaskName::Maze => Recorded { wall_penalty: Some(self.wall_penalty), ..Recorded::default() },
        }
    }

    /// The options a policy's training record gives, the defaults where it has none (older files).
    pub fn of_record(training: Option<&serde_json::Value>) -> Self {
        let d = Self::default();
        let weight = |key: &str, default: f32| training.and_then(|t| t[key].as_f64()).map_or(default, |w| w as f32);
        Self {
            energy_weight: weight("energy_weight", d.energy_weight),
            wall_penalty: weight("wall_penalty", d.wall_penalty),
            speed_weight: weight("speed_weight", d.speed_weight),
            path_rates: training.and_then(|t| serde_json::from_value(t["path_rates"].clone()).ok()),
        }
    }
}

/// The options a policy's record keeps: those of its task.
#[derive(Clone, Copy, Debug, Default)]
struct Recorded {
    energy_weight: Option<f32>,
    wall_penalty: Option<f32>,
    speed_weight: Option<f32>,
    path_rates: Option<(f32, f32)>,
}

/// The task named on the command line, with its options.
pub enum AnyTask {
    Target(Target),
    TimedTarget(TimedTarget),
    Joystick(Joystick),
    Path(PathFollower),
    /// The Maze through its low level (the hierarchy).
    Maze(Maze, LowLevel),
}

impl AnyTask {
    /// `low_level` is read for the Maze only.
    pub fn parse(name: TaskName, options: &TaskOptions, low_level: &Path, model: &MotionModel) -> Result<Self> {
        let TaskOptions { energy_weight, wall_penalty, speed_weight, path_rates } = *options;
        Ok(match name {
            TaskName::Target => Self::Target(Target { energy_weight, ..Target::default() }),
            TaskName::TimedTarget => {
                Self::TimedTarget(TimedTarget { target: Target { energy_weight, ..Target::default() }, ..TimedTarget::default() })
            }
            TaskName::Joystick => Self::Joystick(Joystick { speed_weight, ..Joystick::default() }),
            // The authors' code weights the Path's energy term 0.75 × the Target's.
            TaskName::Path => {
                Self::Path(PathFollower { energy_weight: 0.75 * energy_weight, rates: path_rates, ..PathFollower::default() })
            }
            TaskName::Maze => {
                let read = || -> Result<LowLevel> {
                    let bytes = std::fs::read(low_level)?;
                    Ok(LowLevel::new(Policy::from_bytes(&bytes)?, model)?)
                };
                let low_level = read().with_context(|| format!("the Maze's low-level controller {}", low_level.display()))?;
                Self::Maze(Maze { wall_penalty, ..Maze::default() }, low_level)
            }
        })
    }

    /// What a policy for this task observes beside the pose, and how many actions it gives.
    pub fn observation_and_action(&self, model: &MotionModel) -> (usize, usize) {
        match self {
            Self::Target(_) => (Target::FEATURES, action_size(model, None)),
            Self::TimedTarget(_) => (TimedTarget::FEATURES, action_size(model, None)),
            Self::Joystick(_) => (Joystick::FEATURES, action_size(model, None)),
            Self::Path(_) => (PathFollower::FEATURES, action_size(model, None)),
            Self::Maze(_, low) => (Maze::FEATURES, action_size(model, Some(low))),
        }
    }
}

pub fn run(args: TrainPolicyArgs) -> Result<()> {
    let f = &args.files;
    let outputs: Vec<(&str, &Path)> =
        [("--out", f.out.as_path())].into_iter().chain(f.export.as_deref().map(|e| ("--export", e))).collect();
    let mut inputs = vec![("--mvae", args.mvae.as_path()), ("--dataset", f.dataset.as_path())];
    // The low level is read for the Maze only: the Target's run may write where the Maze reads.
    inputs.extend((args.task == TaskName::Maze).then_some(("--low-level", args.low_level.as_path())));
    inputs.extend(args.init.as_deref().map(|i| ("--init", i)));
    crate::io::distinct_outputs(&outputs, &inputs)?;
    if args.lr_min > args.lr {
        bail!("--lr-min {} is above --lr {}: the learning rate decays from --lr down to --lr-min", args.lr_min, args.lr);
    }
    let (model, data) = crate::io::load_model_and_data(&args.mvae, &args.files.dataset)?;
    let path_rates = match args.path_rates.as_deref() {
        None => None,
        Some(&[lo, hi]) if lo.is_finite() && lo > 0.0 && hi >= lo && hi.is_finite() => Some((lo, hi)),
        Some(r) => bail!("--path-rates takes LO,HI with 0 < LO ≤ HI, got {r:?}"),
    };
    let options =
        TaskOptions { energy_weight: args.energy_weight, wall_penalty: args.wall_penalty, speed_weight: args.speed_weight, path_rates };
    let recorded = options.recorded(args.task);
    match AnyTask::parse(args.task, &options, &args.low_level, &model)? {
        AnyTask::Target(t) => train(&args, &model, &data, t, None, recorded),
        AnyTask::TimedTarget(t) => train(&args, &model, &data, t, None, recorded),
        AnyTask::Joystick(t) => train(&args, &model, &data, t, None, recorded),
        AnyTask::Path(t) => train(&args, &model, &data, t, None, recorded),
        AnyTask::Maze(t, low) => train(&args, &model, &data, t, Some(low), recorded),
    }
}

/// The run's PPO state, its policy's description and the training record it started from: resumed
/// from the checkpoint, started from a policy file (`--init`) or new.
fn start<T: Task>(args: &TrainPolicyArgs, model: &MotionModel, action: usize) -> Result<(Ppo, PolicyInfo, Option<serde_json::Value>)> {
    let cfg = PpoConfig {
        envs: args.envs,
        epochs: args.epochs,
        minibatch: args.minibatch,
        lr: args.lr,
        lr_min: args.lr_min,
        gamma: args.gamma,
        hidden: args.hidden.clone(),
        seed: args.seed,
        episode_frames: T::EPISODE_FRAMES,
        ..PpoConfig::default()
    };
    Ok(if args.resume {
        let bytes = std::fs::read(&args.files.out).with_context(|| format!("reading checkpoint {}", args.files.out.display()))?;
        let (p, info) = Ppo::resume(&bytes).with_context(|| format!("checkpoint {}", args.files.out.display()))?;
        info.check(T::NAME, T::FEATURES, action, model).with_context(|| format!("resuming {}", args.files.out.display()))?;
        println!("resuming {} at update {} ({} frames)", args.files.out.display(), p.update + 1, p.frames);
        (p, info, training_record(&bytes)?.get("init").cloned())
    } else if let Some(path) = &args.init {
        let bytes = std::fs::read(path).with_context(|| format!("reading policy {}", path.display()))?;
        let (p, info) = Ppo::from_policy(&bytes, cfg).with_context(|| format!("policy {}", path.display()))?;
        info.check(T::NAME, T::FEATURES, action, model).with_context(|| format!("starting from {}", path.display()))?;
        let record = training_record(&bytes)?;
        println!("starting from {} ({} frames of training)", path.display(), record["frames"]);
        (p, info, Some(record))
    } else {
        let policy = PolicyConfig { observation: Envs::<T>::observation_size(model), action, hidden: args.hidden.clone() };
        let info = PolicyInfo { config: policy.clone(), task: T::NAME.into(), pose: model.frame_size(), decoder: model.file_hash.clone() };
        (Ppo::new(policy, cfg)?, info, None)
    })
}

fn train<T: Task + Send + Sync>(
    args: &TrainPolicyArgs,
    model: &MotionModel,
    data: &Dataset,
    task: T,
    low_level: Option<LowLevel>,
    recorded: Recorded,
) -> Result<()> {
    let (mut ppo, info, init) = start::<T>(args, model, action_size(model, low_level.as_ref()))?;
    let csv = args.files.out.with_extension("csv");
    let svg = args.files.out.with_extension("curve.svg");
    let per_update = (ppo.cfg.envs * ppo.cfg.episode_frames) as u64;
    let total = args.frames.div_ceil(per_update) as usize;
    let bar = ProgressBar::new(total as u64);
    bar.set_style(ProgressStyle::with_template("{elapsed_precise} [{bar:30}] update {pos}/{len} ETA {eta_precise} {msg}").unwrap());
    bar.set_position(ppo.update as u64);
    bar.reset_eta();
    // A resumed run whose log has already spent the budget trains no further update.
    if args.resume {
        if let Some(spent) = budget_spent(&read_log(&csv)?, ppo.update, args.minutes) {
            println!("time budget reached: {spent:.1} min of training, another update would pass it; nothing to do");
            return Ok(());
        }
    }
    let mut last = UpdateStats::default();
    while ppo.update < total {
        last = ppo.run_update(model, data, &task, low_level.as_ref())?;
        let record = PolicyRecord {
            task: T::NAME.into(),
            energy_weight: recorded.energy_weight,
            wall_penalty: recorded.wall_penalty,
            speed_weight: recorded.speed_weight,
            path_rates: recorded.path_rates,
            ppo: ppo.cfg.clone(),
            updates: ppo.update,
            frames: ppo.frames,
            last,
            dataset: DatasetId::of(data),
            commit: env!("TRAINER_COMMIT").into(),
            init: init.clone(),
        };
        let log = append_log_row(&csv, last)?;
        write_atomic(&args.files.out, &ppo.checkpoint_bytes(&info, &record))?;
        if let Some(e) = &args.files.export {
            write_atomic(e, &ppo.policy_bytes(&info, &record))?;
        }
        plot(&svg, T::NAME, &log)?;
        let line = format!(
            "update {:>4}/{total}: return {:.2}, {:.2} successes/min, value loss {:.3}, clip {:.2}, std {:.2}, lr {:.1e}, {} diverged, {} skipped, {:.0} frames/s (collect {:.1} s, update {:.1} s)",
            last.update, last.episode_return, last.successes_per_minute, last.value_loss, last.clip_fraction, last.mean_std, last.lr, last.diverged, last.skipped_steps, last.frames_per_s, last.collect_s, last.update_s
        );
        bar.set_position(ppo.update as u64);
        bar.set_message(format!("return {:.1}, {:.2}/min", last.episode_return, last.successes_per_minute));
        if bar.is_hidden() {
            println!("{line}");
        } else {
            bar.println(line);
        }
        if let Some(spent) = budget_spent(&log, ppo.update, args.minutes) {
            println!("time budget reached: {spent:.1} min of training, another update would pass it");
            break;
        }
    }
    bar.finish_and_clear();
    println!(
        "done: {} updates, {} frames, last return {:.2}; checkpoint {}",
        ppo.update,
        ppo.frames,
        last.episode_return,
        args.files.out.display()
    );
    Ok(())
}

/// The record a policy or checkpoint file keeps of its training ([`PolicyRecord`], as written by
/// whichever trainer wrote the file).
fn training_record(bytes: &[u8]) -> Result<serde_json::Value> {
    Ok(mvae::tensor_file::TensorFile::from_bytes(bytes)?.meta_json("training")?)
}

impl LogRow for UpdateStats {
    fn number(&self) -> usize {
        self.update
    }
}

/// The minutes of training the log records through update `through`, when one more update, as long as
/// the last one, would take them past the `--minutes` budget (so a run's logged time stays within it).
fn budget_spent(log: &[UpdateStats], through: usize, minutes: Option<f64>) -> Option<f64> {
    let spent = training_seconds(log, through) / 60.0;
    let next = log.iter().rfind(|r| r.update <= through).map_or(0.0, update_seconds) / 60.0;
    minutes.filter(|&m| spent + next > m).map(|_| spent)
}

/// Σ (collect_s + update_s) over the log's rows up to update `through`: the time this run has spent training.
/// (Rows past the checkpoint, logged by a run killed before it saved, are not counted.)
fn training_seconds(log: &[UpdateStats], through: usize) -> f64 {
    log.iter().filter(|r| r.update <= through).map(update_seconds).sum()
}

/// One update's collect_s + update_s; a time that is not a number counts as none.
fn update_seconds(r: &UpdateStats) -> f64 {
    [r.collect_s, r.update_s].into_iter().filter(|v| !v.is_nan()).map(f64::from).sum()
}

/// Return and successes per minute against millions of frames.
fn plot(svg: &Path, task: &str, log: &[UpdateStats]) -> Result<()> {
    let series = |y: fn(&UpdateStats) -> f32| log.iter().map(|r| (r.frames as f32 / 1e6, y(r))).collect::<Vec<_>>();
    crate::plot::learning_curves(
        svg,
        &format!("PPO, {task}"),
        "million frames",
        &[("episode return", series(|r| r.episode_return)), ("successes per minute", series(|r| r.successes_per_minute))],
    )
    .context("writing the learning curve")
}

#[cfg(test)]
mod tests {
    #[test]
    fn training_time_sums_collection_and_update_over_the_log() {
        let row = |n: usize, collect: f32, update: f32| super::UpdateStats {
            update: n,
            collect_s: collect,
            update_s: update,
            ..Default::default()
        };
        let log = [row(1, 20.0, 30.5), row(2, 10.0, 5.0)];
        assert!((super::training_seconds(&log, 2) - 65.5).abs() < 1e-6);
        assert!((super::training_seconds(&log, 1) - 50.5).abs() < 1e-6);
        // After 65.5 s, another 15 s update would pass 80 s; after 50.5 s, another 50.5 s would pass 100 s.
        assert!(super::budget_spent(&log, 2, Some(80.0 / 60.0)).is_some_and(|m| (m - 65.5 / 60.0).abs() < 1e-9));
        assert!(super::budget_spent(&log, 1, Some(100.0 / 60.0)).is_some());
        // ... and within 81 s and 101 s they fit.
        assert_eq!(super::budget_spent(&log, 2, Some(81.0 / 60.0)), None);
        assert_eq!(super::budget_spent(&log, 1, Some(101.0 / 60.0)), None);
        assert_eq!(super::budget_spent(&log, 2, None), None);
    }

    #[test]
    fn command_line_names_are_the_tasks_names() {
        use clap::ValueEnum;
        for t in super::TaskName::value_variants() {
            assert_eq!(t.to_possible_value().unwrap().get_name(), t.name());
        }
    }
}
