//! `trainer generate`: motion from the decoder under a controller (the random walk or a task
//! policy), written as BVH in the hierarchy the training data came in (`mvae::bvh::Rig`).

use crate::train_policy::{AnyTask, TaskName, TaskOptions};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use mvae::bvh::Rig;
use mvae::controller::policy::Policy;
use mvae::controller::Characters;
use mvae::dataset::{Clip, Dataset};
use mvae::env::Envs;
use mvae::model::MotionModel;
use mvae::recording::Recording;
use mvae::task::Task;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Controller {
    /// The paper's random walk: z ~ N(0, I) every frame.
    RandomWalk,
    Target,
    TimedTarget,
    Joystick,
    Path,
    Maze,
}

impl Controller {
    pub fn task(self) -> Option<TaskName> {
        match self {
            Self::RandomWalk => None,
            Self::Target => Some(TaskName::Target),
            Self::TimedTarget => Some(TaskName::TimedTarget),
            Self::Joystick => Some(TaskName::Joystick),
            Self::Path => Some(TaskName::Path),
            Self::Maze => Some(TaskName::Maze),
        }
    }
}

/// Command-line arguments of `trainer generate`.
#[derive(clap::Args)]
pub struct GenerateArgs {
    #[arg(long, value_enum)]
    pub controller: Controller,
    /// The task policy (default `assets/<controller>.safetensors`).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// The Maze's low-level controller (a Target policy).
    #[arg(long, default_value = "assets/target.safetensors")]
    pub low_level: PathBuf,
    #[arg(long, default_value = "assets/mvae.safetensors")]
    pub mvae: PathBuf,
    /// Start poses (a random frame each) and the BVH rig to write in: this dataset's.
    #[arg(long, default_value = "assets/clips.safetensors")]
    pub dataset: PathBuf,
    /// Frames to generate after the start pose (the file has one more: the start).
    #[arg(long, default_value_t = 900, value_parser = crate::flags::count_to(crate::flags::MAX_GENERATED_FRAMES))]
    pub frames: usize,
    /// Characters, one file each: OUT, or OUT-1.bvh … OUT-K.bvh for more than one.
    #[arg(long, default_value_t = 1, value_parser = crate::flags::count_to(crate::flags::MAX_CHARACTERS))]
    pub characters: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The BVH file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the generated poses as a dataset file (one clip per character, the start pose
    /// left out), to compare with `trainer import` of the BVH.
    #[arg(long)]
    pub features: Option<PathBuf>,
}

/// Why a character's take ended before `--frames`.
const ENDED: &str = "its episode ended (a diverged pose, or the Maze's wall)";

/// The takes being recorded, and which characters are still in theirs.
struct Takes {
    recordings: Vec<Recording>,
    live: Vec<bool>,
}

impl Takes {
    /// Each live character's pose and root, appended to its take; `ended` characters stop first.
    fn record(&mut self, chars: &Characters, ended: impl Fn(usize) -> bool) {
        for (i, take) in self.recordings.iter_mut().enumerate() {
            self.live[i] &= !ended(i);
            if self.live[i] {
                take.push(chars.roots[i], chars.pose(i));
            }
        }
    }
}

/// `characters` takes of `frames` frames after a random start pose each, under `task`'s policy or
/// the random walk; a take stops early when its episode ends (the character would be moved to a
/// new start).
pub fn generate(
    model: &MotionModel,
    data: &Dataset,
    task: Option<(AnyTask, Policy)>,
    frames: usize,
    characters: usize,
    seed: u64,
    bar: &ProgressBar,
) -> Result<Vec<Recording>> {
    let mut takes = Takes { recordings: vec![Recording::new(frames + 1, model.frame_size()); characters], live: vec![true; characters] };
    let Some((task, policy)) = task else {
        let mut rng = SmallRng::seed_from_u64(seed);
        let starts: Vec<&[f32]> = (0..characters).map(|_| data.frame(rng.random_range(0..data.num_frames()))).collect();
        let mut chars = Characters::new(model, &starts, vec![Default::default(); characters]);
        takes.record(&chars, |_| false);
        let m = &model.info;
        for _ in 0..frames {
            chars.random_walk_step(model, &mut rng);
            takes.record(&chars, |i| mvae::divergence::character_diverged(&m.skeleton, &m.layout, chars.pose(i), &chars.roots[i]));
            bar.inc(1);
        }
        return Ok(takes.recordings);
    };
    fn run<T: Task>(
        model: &MotionModel,
        data: &Dataset,
        mut envs: Envs<T>,
        policy: &Policy,
        frames: usize,
        takes: &mut Takes,
        bar: &ProgressBar,
    ) -> Result<()> {
        takes.record(&envs.chars, |_| false);
        for _ in 0..frames {
            let s = envs.step_policy(model, data, policy, 0.0)?;
            takes.record(&envs.chars, |i| s.terminal[i]);
            bar.inc(1);
        }
        Ok(())
    }
    let (n, t) = (characters, &mut takes);
    match task {
        AnyTask::Target(k) => run(model, data, Envs::new(model, data, k, None, n, seed), &policy, frames, t, bar)?,
        AnyTask::TimedTarget(k) => run(model, data, Envs::new(model, data, k, None, n, seed), &policy, frames, t, bar)?,
        AnyTask::Joystick(k) => run(model, data, Envs::new(model, data, k, None, n, seed), &policy, frames, t, bar)?,
        AnyTask::Path(k) => run(model, data, Envs::new(model, data, k, None, n, seed), &policy, frames, t, bar)?,
        AnyTask::Maze(k, low) => run(model, data, Envs::new(model, data, k, Some(low), n, seed), &policy, frames, t, bar)?,
    }
    Ok(takes.recordings)
}

/// The rig to write in: the dataset's, else the model's.
pub fn rig_of(model: &MotionModel, data: &Dataset, dataset: &Path) -> Result<Rig> {
    data.skeleton.rig.clone().or_else(|| model.info.skeleton.rig.clone()).with_context(|| {
        format!(
            "{} and its model carry no BVH rig (they were written before BVH export existed): import the data again \
             with this trainer, or export the clips again (`trainer export-clips`)",
            dataset.display()
        )
    })
}

/// The file of character `k` (from 0) of `n`: `out` itself for one, `out-1.bvh` … for more.
pub fn take_path(out: &Path, k: usize, n: usize) -> PathBuf {
    if n == 1 {
        return out.to_path_buf();
    }
    let stem = out.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    out.with_file_name(format!("{stem}-{}.bvh", k + 1))
}

/// `trainer generate`.
pub fn run(args: GenerateArgs) -> Result<()> {
    let GenerateArgs { controller, policy, low_level, mvae, dataset, frames, characters, seed, out, features } = args;
    if (frames as u64 + 1) * characters as u64 > crate::flags::MAX_GENERATED_TOTAL {
        bail!("--frames {frames} × --characters {characters} is more than {} frames in all", crate::flags::MAX_GENERATED_TOTAL);
    }
    let outs: Vec<PathBuf> = (0..characters).map(|k| take_path(&out, k, characters)).collect();
    let mut named: Vec<(&str, &Path)> = outs.iter().map(|p| ("--out", p.as_path())).collect();
    named.extend(features.as_deref().map(|f| ("--features", f)));
    let policy_path = policy.unwrap_or_else(|| PathBuf::from(format!("assets/{}.safetensors", controller_file(controller))));
    let mut inputs = vec![("--mvae", mvae.as_path()), ("--dataset", dataset.as_path())];
    if controller != Controller::RandomWalk {
        inputs.push(("--policy", policy_path.as_path()));
    }
    crate::io::distinct_outputs(&named, &inputs)?;
    let (model, data) = crate::io::load_model_and_data(&mvae, &dataset)?;
    let rig = rig_of(&model, &data, &dataset)?;
    if rig.pose_joints() != model.info.layout.joints {
        bail!("the rig of {} has {} pose joints, the model {}", dataset.display(), rig.pose_joints(), model.info.layout.joints);
    }
    let task = match controller.task() {
        None => None,
        Some(name) => {
            let bytes = std::fs::read(&policy_path).with_context(|| format!("reading {}", policy_path.display()))?;
            let policy = Policy::from_bytes(&bytes).with_context(|| format!("loading {}", policy_path.display()))?;
            let task = AnyTask::parse(name, &TaskOptions::of_record(policy.training.as_ref()), &low_level, &model)?;
            let (f, a) = task.observation_and_action(&model);
            policy.info.check(name.name(), f, a, &model).with_context(|| format!("{}", policy_path.display()))?;
            Some((task, policy))
        }
    };
    let bar = ProgressBar::new(frames as u64);
    bar.set_style(ProgressStyle::with_template("{spinner} generating [{bar:40}] {pos}/{len} frames ({eta})").unwrap());
    let takes = generate(&model, &data, task, frames, characters, seed, &bar)?;
    bar.finish_and_clear();
    let layout = model.info.layout;
    for (take, path) in takes.iter().zip(&outs) {
        let text = take.to_bvh_text(&layout, &rig, data.fps, take.len())?;
        crate::io::write_atomic(path, text.as_bytes())?;
        let note = if take.len() < frames + 1 { format!(" (stopped: {ENDED})") } else { String::new() };
        println!("wrote {}: {} frames at {:.0} fps{note}", path.display(), take.len(), data.fps);
    }
    if let Some(f) = features {
        let clips = takes
            .iter()
            .enumerate()
            .map(|(k, t)| {
                let clip = Clip {
                    name: format!("character-{}", k + 1),
                    start: 0,
                    end: 0,
                    content: Some("generated".into()),
                    style: None,
                    mirrored: false,
                    sources: vec![],
                    trimmed: 0,
                };
                (clip, t.poses().skip(1).map(<[f32]>::to_vec).collect())
            })
            .collect();
        let d = Dataset::new(layout, data.skeleton.clone(), clips, data.fps);
        crate::io::write_atomic(&f, &d.to_bytes())?;
        println!("wrote {}: the generated poses", f.display());
    }
    Ok(())
}

/// The policy file a controller loads by default.
fn controller_file(c: Controller) -> &'static str {
    c.task().map_or("random-walk", TaskName::name)
}
