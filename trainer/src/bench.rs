//! Throughput benchmarks that print numbers (docs/benchmarks.md): the native decoder and MPC, and
//! the MVAE training step.

use crate::train::{default_shards, TrainConfig, Trainer};
use anyhow::Result;
use mvae::controller::mpc::{control_step, Plan};
use mvae::dataset::Dataset;
use mvae::model::{MvaeConfig, Precision};
use std::path::PathBuf;
use std::time::Instant;

/// Command-line arguments of `trainer bench-decoder`.
#[derive(clap::Args)]
pub struct BenchDecoderArgs {
    #[arg(long, default_value = "assets/mvae.safetensors")]
    pub model: PathBuf,
    #[arg(long, default_value = "assets/clips.safetensors")]
    pub clips: PathBuf,
}

/// `trainer bench-decoder`.
pub fn decoder(args: BenchDecoderArgs) -> Result<()> {
    let BenchDecoderArgs { model, clips } = args;
    let (m, clips) = crate::io::load_model_and_data(&model, &clips)?;
    use mvae::model::fast_decoder::{GemmLayer, Int16Layer, Layer, PackedLayer};
    use mvae::model::{Condition, FastDecoder};
    /// Rows/s of one layer kind's decoder at `batch`, over `iters` calls.
    fn rows_per_s<L: Layer>(m: &mvae::model::MotionModel, batch: usize, iters: usize) -> Result<f64> {
        let d: FastDecoder<L> = FastDecoder::new(&m.decoder)?;
        let (prev, z) = (vec![0.0; batch * m.pose_size()], vec![0.0; batch * m.latent_size()]);
        let t = Instant::now();
        for _ in 0..iters {
            d.forward(Condition::Rows(&prev), &z, batch);
        }
        Ok((batch * iters) as f64 / t.elapsed().as_secs_f64())
    }
    // 50: a collection group's batch (trainer train-policy).
    for batch in [1usize, 50, 200] {
        let iters = 4000 / batch.min(40);
        let prev = candle_core::Tensor::zeros((batch, m.pose_size()), candle_core::DType::F32, &candle_core::Device::Cpu)?;
        let z = candle_core::Tensor::zeros((batch, m.latent_size()), candle_core::DType::F32, &candle_core::Device::Cpu)?;
        let t = Instant::now();
        for _ in 0..iters {
            m.decode(&prev, &z)?;
        }
        println!("native decoder (candle) batch {batch:>3}: {:>7.0} rows/s", (batch * iters) as f64 / t.elapsed().as_secs_f64());
        // The page's kernel (here on SSE lanes), the native f32 decoder (gemm) and the planners' int16.
        println!("native decoder (kernel, F32) batch {batch:>3}: {:>7.0} rows/s", rows_per_s::<PackedLayer>(&m, batch, iters)?);
        println!("native decoder (gemm, F32) batch {batch:>3}: {:>7.0} rows/s", rows_per_s::<GemmLayer>(&m, batch, iters)?);
        println!("native decoder (kernel, Int16) batch {batch:>3}: {:>7.0} rows/s", rows_per_s::<Int16Layer>(&m, batch, iters)?);
    }
    for precision in [Precision::F32, Precision::Int16] {
        let mut chars = mvae::controller::Characters::new(&m, &[clips.frame(0)], vec![Default::default()]);
        let task = mvae::task::Target::default();
        let mut rng = <rand::rngs::SmallRng as rand::SeedableRng>::seed_from_u64(1);
        let t = Instant::now();
        let mut steps = 0;
        while t.elapsed().as_secs_f32() < 3.0 {
            control_step(&m, &mut chars, &task, Plan { precision, ..Plan::default() }, &mut rng)?;
            steps += 1;
        }
        println!(
            "native MPC N=200 H=4 (kernel, rollouts in {precision:?}): {:.1} control steps/s",
            steps as f64 / t.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// Command-line arguments of `trainer bench-train`.
#[derive(clap::Args)]
pub struct BenchTrainArgs {
    #[arg(long)]
    pub dataset: PathBuf,
    #[arg(long, default_value = "64,256", value_delimiter = ',', value_parser = crate::flags::count_to(crate::flags::MAX_BATCH))]
    pub batch_sizes: Vec<usize>,
    /// Mini-batches (rollouts of 8 steps) timed per batch size.
    #[arg(long, default_value_t = 20, value_parser = crate::flags::count())]
    pub batches: usize,
}

/// `trainer bench-train`: a warm-up epoch, then the timed one and a per-step profile.
pub fn train(args: BenchTrainArgs) -> Result<()> {
    let BenchTrainArgs { dataset, batch_sizes, batches } = args;
    let data = Dataset::load(&dataset).map_err(anyhow::Error::msg)?;
    for b in batch_sizes {
        let cfg =
            |n: usize| TrainConfig { batch_size: b, rollouts_per_epoch: Some(b * n), shards: default_shards(b), ..TrainConfig::default() };
        Trainer::new(&data, MvaeConfig::paper(data.layout.dim()), cfg(2))?.run_epoch(|_, _, _, _| {})?;
        let mut t = Trainer::new(&data, MvaeConfig::paper(data.layout.dim()), cfg(batches))?;
        let s = t.run_epoch(|_, _, _, _| {})?;
        let [fb, a] = t.profile_step(10)?;
        println!(
            "batch {b:>4}: {:>8.0} frames/s ({} rollouts of {} steps, {} shards); per step: forward+backward {fb:.2} ms, adam {a:.2} ms",
            s.frames_per_s, batches, t.cfg.rollout, t.cfg.shards
        );
    }
    Ok(())
}

/// Command-line arguments of `trainer bench-policy`.
#[derive(clap::Args)]
pub struct BenchPolicyArgs {
    #[arg(long, default_value = "assets/mvae.safetensors")]
    pub mvae: PathBuf,
    /// Start poses.
    #[arg(long, default_value = "assets/clips.safetensors")]
    pub dataset: PathBuf,
    /// PPO updates timed (the paper's settings: 100 characters × 1200 frames, 10 epochs of 1000).
    #[arg(long, default_value_t = 2, value_parser = crate::flags::count())]
    pub updates: usize,
    /// Hidden layers of the actor and critic (the paper: 256,256; the authors' code: 256,256,256).
    #[arg(long, default_value = "256,256", value_delimiter = ',', value_parser = crate::flags::count_to(crate::flags::MAX_WIDTH))]
    pub hidden: Vec<usize>,
}

/// `trainer bench-policy`: collection (env frames/s), the update (samples/s over its epochs) and
/// end to end, on the Target task with the paper's PPO settings.
pub fn policy(args: BenchPolicyArgs) -> Result<()> {
    use crate::ppo::{Ppo, PpoConfig};
    use mvae::controller::policy::PolicyConfig;
    use mvae::env::Envs;
    use mvae::task::Target;
    let (model, data) = crate::io::load_model_and_data(&args.mvae, &args.dataset)?;
    let policy =
        PolicyConfig { hidden: args.hidden.clone(), ..PolicyConfig::paper(Envs::<Target>::observation_size(&model), model.latent_size()) };
    let mut ppo = Ppo::new(policy, PpoConfig::default())?;
    for _ in 0..args.updates {
        let t = Instant::now();
        let r = ppo.collect(&model, &data, &Target::default(), None);
        let collect = t.elapsed().as_secs_f64();
        let t = Instant::now();
        ppo.optimise(&r);
        let update = t.elapsed().as_secs_f64();
        ppo.update += 1;
        let n = r.rows as f64;
        println!(
            "collection {:>6.0} env frames/s ({collect:.1} s), update {:>7.0} samples/s over {} epochs ({update:.1} s), end to end {:>6.0} frames/s",
            n / collect,
            n * ppo.cfg.epochs as f64 / update,
            ppo.cfg.epochs,
            n / (collect + update)
        );
    }
    Ok(())
}
