use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::time::Instant;
use trainer::import::{collect_files, import, parse_axis, summary, ImportOptions};
use trainer::io::write_atomic;
use trainer::train::{default_shards, TrainConfig, Trainer};
use mvae::dataset::Dataset;
use mvae::model::MvaeConfig;
use indicatif::{ProgressBar, ProgressStyle};
use anyhow::Context;

#[derive(Parser)]
#[command(name = "trainer", about = "Motion VAE trainer: import BVH, train and evaluate models for the playground")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Read BVH files and write one pose dataset (safetensors, see docs/formats.md).
    Import {
        /// BVH files or folders (searched recursively). With --list, the folder the list is relative to.
        #[arg(long, num_args = 1.., required = true)]
        data: Vec<PathBuf>,
        /// Output dataset file.
        #[arg(long)]
        out: PathBuf,
        /// Also add a left/right mirrored copy of every clip.
        #[arg(long)]
        mirror: bool,
        /// Text file with one BVH path per line, relative to --data.
        #[arg(long)]
        list: Option<PathBuf>,
        /// Report and skip unreadable files instead of failing.
        #[arg(long)]
        skip_bad: bool,
        /// Joint whose ground projection is the root (default: first joint after a static dummy root).
        #[arg(long)]
        root_joint: Option<String>,
        /// Local forward axis of the root joint.
        #[arg(long, default_value = "+z", value_parser = parse_axis)]
        forward_axis: glam::Vec3,
        /// Local up axis of the root joint (stored with forward as each joint's orientation).
        #[arg(long, default_value = "+x", value_parser = parse_axis)]
        up_axis: glam::Vec3,
        /// Scale from BVH units to metres.
        #[arg(long, default_value_t = 0.01)]
        scale: f32,
    },
    /// Train the MVAE (β-VAE with scheduled sampling). Writes a checkpoint every epoch.
    TrainMvae {
        #[arg(long)]
        dataset: PathBuf,
        /// Checkpoint (full model + optimizer); a CSV log and a loss plot are written beside it.
        #[arg(long)]
        out: PathBuf,
        /// Also write the page's decoder file here after every epoch (e.g. assets/mvae.safetensors).
        #[arg(long)]
        export: Option<PathBuf>,
        /// Epochs of the supervised, scheduled-sampling and autoregressive phases.
        #[arg(long, default_value = "20,20,140", value_delimiter = ',')]
        epochs: Vec<usize>,
        #[arg(long, default_value_t = 64)]
        batch_size: usize,
        #[arg(long, default_value_t = 8)]
        rollout: usize,
        #[arg(long, default_value_t = 1e-4)]
        lr: f32,
        /// Weight of the KL term, both terms summed over their elements (docs/mvae-training.md: 0.5 measured best).
        #[arg(long, default_value_t = 0.5)]
        beta: f32,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Rollouts per epoch: the paper's data gave 30,000 (its frame count); 0 takes one per valid start frame.
        #[arg(long, default_value_t = 30_000)]
        rollouts_per_epoch: usize,
        /// Hold out one source clip in this many, with its mirror, for the evaluation (0: none).
        #[arg(long, default_value_t = 25)]
        hold_out_every: usize,
        /// Store the exported decoder in f16.
        #[arg(long)]
        f16: bool,
        /// Continue from the checkpoint at --out (same schedule position).
        #[arg(long)]
        resume: bool,
    },
    /// Evaluate a model with random walks against the mocap (foot skate, bone error, divergence, ...).
    EvalMvae {
        /// Model file or training checkpoint.
        #[arg(long)]
        model: PathBuf,
        #[arg(long)]
        dataset: PathBuf,
        /// Print JSON only.
        #[arg(long)]
        json: bool,
        #[arg(long, default_value_t = 64)]
        walks: usize,
        #[arg(long, default_value_t = 10_000)]
        frames: usize,
        /// Also compare against this model (e.g. its f16 export): same latents, joint drift.
        #[arg(long)]
        against: Option<PathBuf>,
    },
    /// Write the page's decoder file from a training checkpoint.
    ExportModel {
        #[arg(long)]
        checkpoint: PathBuf,
        #[arg(long, default_value = "assets/mvae.safetensors")]
        out: PathBuf,
        /// Store weights in f16 (half the download).
        #[arg(long)]
        f16: bool,
    },
    /// Write a few clips of a dataset for the page (start poses, playback, reference trajectories).
    ExportClips {
        #[arg(long)]
        dataset: PathBuf,
        #[arg(long, default_value = "assets/clips.safetensors")]
        out: PathBuf,
        /// Clips taken per content label (unmirrored, in file order).
        #[arg(long, default_value_t = 2)]
        per_content: usize,
    },
    /// Print native decoder calls/s (batch 1 and 200) and MPC control steps/s (N = 200, H = 4).
    BenchDecoder {
        #[arg(long, default_value = "assets/mvae.safetensors")]
        model: PathBuf,
        #[arg(long, default_value = "assets/clips.safetensors")]
        clips: PathBuf,
    },
    /// Print training throughput (frame-steps of the rollout per second) for some batch sizes.
    BenchTrain {
        #[arg(long)]
        dataset: PathBuf,
        #[arg(long, default_value = "64,256", value_delimiter = ',')]
        batch_sizes: Vec<usize>,
        /// Mini-batches (rollouts of 8 steps) timed per batch size.
        #[arg(long, default_value_t = 20)]
        batches: usize,
    },
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Import { data, out, mirror, list, skip_bad, root_joint, forward_axis, up_axis, scale } => {
            let t = Instant::now();
            let files = collect_files(&data, list.as_deref())?;
            let opts = ImportOptions { mirror, skip_bad, root_joint, forward: forward_axis, up: up_axis, scale };
            let report = import(&files, &opts, true)?;
            write_atomic(&out, &report.dataset.to_bytes())?;
            print!("{}", summary(&report.dataset));
            if !report.skipped.is_empty() {
                println!("skipped {} file(s):", report.skipped.len());
                for s in &report.skipped {
                    println!("  {s}");
                }
            }
            println!("wrote {} in {:.1} s", out.display(), t.elapsed().as_secs_f32());
        }
        Command::TrainMvae { dataset, out, export, epochs, batch_size, rollout, lr, beta, seed, rollouts_per_epoch, hold_out_every, f16, resume } => {
            let data = Dataset::load(&dataset).map_err(anyhow::Error::msg)?;
            let mut trainer = if resume {
                let t = Trainer::resume(&data, &out)?;
                println!("resuming {} at epoch {} of {}", out.display(), t.epoch + 1, t.cfg.total_epochs());
                t
            } else {
                let [sup, ramp, auto] = epochs[..] else { anyhow::bail!("--epochs takes three numbers: supervised,ramp,autoregressive") };
                let shards = default_shards(batch_size);
                let rollouts_per_epoch = (rollouts_per_epoch > 0).then_some(rollouts_per_epoch);
                let cfg = TrainConfig { epochs: [sup, ramp, auto], batch_size, rollout, lr, beta, seed, rollouts_per_epoch, shards, hold_out_every };
                Trainer::new(&data, MvaeConfig::paper(data.layout.dim()), cfg)?
            };
            let held: Vec<&mvae::dataset::Clip> = data.clips.iter().filter(|c| trainer::train::held_out(c, trainer.cfg.hold_out_every)).collect();
            println!("holding out {} of {} clips ({} frames) for evaluation", held.len(), data.clips.len(), held.iter().map(|c| c.len()).sum::<usize>());
            train_loop(&mut trainer, &out, export.as_deref(), f16)?;
        }
        Command::EvalMvae { model, dataset, json, walks, frames, against } => {
            let data = Dataset::load(&dataset).map_err(anyhow::Error::msg)?;
            let bytes = std::fs::read(&model).with_context(|| format!("reading {}", model.display()))?;
            let m = mvae::weights::MotionModel::from_bytes(&bytes).with_context(|| format!("loading {}", model.display()))?;
            let t = Instant::now();
            let opts = trainer::eval::EvalOptions { starts: walks, frames, ..Default::default() };
            let mut report = trainer::eval::evaluate(&m, &data, &opts)?;
            let file = mvae::tensor_file::TensorFile::from_bytes(&bytes)?;
            let record: Option<trainer::train::TrainingRecord> = file.meta_json("training").ok();
            report["training"] = serde_json::to_value(&record)?;
            // Held-out reconstruction needs the encoder, which only checkpoints keep.
            let cfg = record.as_ref().map(|r| r.config.clone()).or_else(|| file.meta_json::<trainer::train::TrainConfig>("train").ok());
            report["reconstruction"] = match cfg {
                Some(c) if file.f32s.contains_key("encoder.fc1.weight") => {
                    trainer::eval::reconstruction(&file, &m, &data, |clip| trainer::train::held_out(clip, c.hold_out_every))?
                }
                _ => serde_json::json!("needs a training checkpoint (it keeps the encoder and the held-out clips)"),
            };
            if let Some(other) = against {
                let bytes = std::fs::read(&other).with_context(|| format!("reading {}", other.display()))?;
                let o = mvae::weights::MotionModel::from_bytes(&bytes).with_context(|| format!("loading {}", other.display()))?;
                report["against"] = trainer::eval::compare(&m, &o, &data, walks, &[30, 100, 300], 11)?;
                report["against"]["model"] = serde_json::json!(other.display().to_string());
            }
            println!("{}", serde_json::to_string_pretty(&report)?);
            if !json {
                eprintln!("evaluated in {:.1} s", t.elapsed().as_secs_f32());
            }
        }
        Command::ExportModel { checkpoint, out, f16 } => {
            let bytes = std::fs::read(&checkpoint).with_context(|| format!("reading {}", checkpoint.display()))?;
            let model = trainer::train::export_checkpoint(&bytes, f16)?;
            write_atomic(&out, &model)?;
            println!("wrote {} ({:.1} MB)", out.display(), model.len() as f64 / 1e6);
        }
        Command::ExportClips { dataset, out, per_content } => {
            let data = Dataset::load(&dataset).map_err(anyhow::Error::msg)?;
            let mut taken: std::collections::BTreeMap<Option<String>, usize> = Default::default();
            let picked: Vec<usize> = (0..data.clips.len())
                .filter(|&i| {
                    let c = &data.clips[i];
                    let n = taken.entry(c.content.clone()).or_default();
                    let take = !c.mirrored && *n < per_content;
                    *n += usize::from(take);
                    take
                })
                .collect();
            let sub = data.subset(&picked);
            write_atomic(&out, &sub.to_bytes())?;
            println!("wrote {} clips, {} frames to {}", sub.clips.len(), sub.num_frames(), out.display());
        }
        Command::BenchDecoder { model, clips } => {
            let m = mvae::weights::MotionModel::from_bytes(&std::fs::read(&model).with_context(|| format!("reading {}", model.display()))?)?;
            let clips = Dataset::load(&clips).map_err(anyhow::Error::msg)?;
            for batch in [1usize, 200] {
                let iters = if batch == 1 { 4000 } else { 100 };
                let prev = candle_core::Tensor::zeros((batch, m.frame_size()), candle_core::DType::F32, &candle_core::Device::Cpu)?;
                let z = candle_core::Tensor::zeros((batch, m.latent_size()), candle_core::DType::F32, &candle_core::Device::Cpu)?;
                let t = Instant::now();
                for _ in 0..iters {
                    m.decode(&prev, &z)?;
                }
                println!("native decoder (candle) batch {batch:>3}: {:>7.0} calls/s", (batch * iters) as f64 / t.elapsed().as_secs_f64());
                let (prev, z) = (vec![0.0; batch * m.frame_size()], vec![0.0; batch * m.latent_size()]);
                let t = Instant::now();
                for _ in 0..iters {
                    m.decode_slices(mvae::fast_decoder::Condition::Rows(&prev), &z, batch);
                }
                println!("native decoder (kernel) batch {batch:>3}: {:>7.0} calls/s", (batch * iters) as f64 / t.elapsed().as_secs_f64());
            }
            let mut chars = mvae::controller::Characters::new(&m, &[clips.frame(0)], vec![Default::default()]);
            let task = mvae::task::Target::default();
            let mut rng = <rand::rngs::SmallRng as rand::SeedableRng>::seed_from_u64(1);
            let t = Instant::now();
            let mut steps = 0;
            while t.elapsed().as_secs_f32() < 3.0 {
                mvae::controller::mpc::control_step(&m, &mut chars, &task, 200, 4, &mut rng)?;
                steps += 1;
            }
            println!("native MPC N=200 H=4 (kernel): {:.1} control steps/s", steps as f64 / t.elapsed().as_secs_f64());
        }
        Command::BenchTrain { dataset, batch_sizes, batches } => {
            let data = Dataset::load(&dataset).map_err(anyhow::Error::msg)?;
            for b in batch_sizes {
                let cfg = |n: usize| TrainConfig { batch_size: b, rollouts_per_epoch: Some(b * n), shards: default_shards(b), ..TrainConfig::default() };
                Trainer::new(&data, MvaeConfig::paper(data.layout.dim()), cfg(2))?.run_epoch(|_, _, _, _| {})?;
                let mut t = Trainer::new(&data, MvaeConfig::paper(data.layout.dim()), cfg(batches))?;
                let s = t.run_epoch(|_, _, _, _| {})?;
                let [fb, a] = t.profile_step(10)?;
                println!(
                    "batch {b:>4}: {:>8.0} frames/s ({} rollouts of {} steps, {} shards); per step: forward+backward {fb:.2} ms, adam {a:.2} ms",
                    s.frames_per_s, batches, t.cfg.rollout, t.cfg.shards
                );
            }
        }
    }
    Ok(())
}

/// Epoch loop with progress bar, CSV log, loss plot and an atomic checkpoint after every epoch.
fn train_loop(t: &mut Trainer, out: &std::path::Path, export: Option<&std::path::Path>, f16: bool) -> Result<()> {
    let csv = out.with_extension("csv");
    let svg = out.with_extension("loss.svg");
    if t.epoch == 0 {
        write_atomic(&csv, b"epoch,recon,kl,recon_over_kl,ground_truth_p,lr,frames_per_s\n")?;
    }
    let total = t.cfg.total_epochs();
    let batches = t.batches_per_epoch();
    let bar = ProgressBar::new((total * batches) as u64);
    bar.set_style(ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {percent}% ETA {eta_precise} {msg}").unwrap());
    bar.set_position((t.epoch * batches) as u64);
    bar.reset_eta();
    while t.epoch < total {
        let epoch = t.epoch;
        let s = t.run_epoch(|b, _, r, k| {
            bar.set_position((epoch * batches + b) as u64);
            bar.set_message(format!("epoch {}/{} recon {r:.4} kl {k:.4}", epoch + 1, total));
            if bar.is_hidden() && b % (batches / 10).max(1) == 0 {
                println!("epoch {}/{total} batch {b}/{batches}: recon {r:.5} kl {k:.5}", epoch + 1);
            }
        })?;
        let mut log = std::fs::read_to_string(&csv).unwrap_or_default();
        log += &format!("{},{},{},{},{},{},{}\n", s.epoch + 1, s.recon, s.kl, s.recon / s.kl, s.p, s.lr, s.frames_per_s);
        write_atomic(&csv, log.as_bytes())?;
        t.save_checkpoint(out)?;
        if let Some(e) = export {
            write_atomic(e, &t.export_decoder(f16))?;
        }
        let rows: Vec<Vec<f32>> = log.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap_or(f32::NAN)).collect()).collect();
        trainer::plot::loss_curves(&svg, "MVAE training", &[("reconstruction (MSE)", rows.iter().map(|r| r[1]).collect()), ("KL", rows.iter().map(|r| r[2]).collect())])
            .context("writing loss plot")?;
        let line = format!(
            "epoch {:>3}/{total}: recon {:.5} kl {:.5} recon/kl {:.2} p {:.2} lr {:.2e} {:.0} frames/s",
            s.epoch + 1,
            s.recon,
            s.kl,
            s.recon / s.kl,
            s.p,
            s.lr,
            s.frames_per_s
        );
        // println on a hidden bar (output not a terminal, e.g. a log file) prints nothing.
        if bar.is_hidden() {
            println!("{line}");
        } else {
            bar.println(line);
        }
    }
    bar.finish_and_clear();
    println!("done: {} epochs, checkpoint {}", total, out.display());
    Ok(())
}
