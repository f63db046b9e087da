//! How often 16-bit rollouts choose what f32 rollouts choose (issue 15's ranking agreement).
//!
//! cargo run --release -p trainer --example mpc_ranking -- [states] [seed]
//! For each state (a frame of the page's clips, a target 2–8 m away at any bearing), the same
//! N = 200 latents (H = 4) are rolled out in both precisions. Reports how often the int16 best is
//! the f32 best, how often it is among the f32 top 5, and the regret: the f32 best score minus
//! the f32 score of the int16 choice, as a share of the f32 scores' spread (best − median).

use glam::Vec2;
use mvae::character::Root;
use mvae::controller::mpc;
use mvae::dataset::Dataset;
use mvae::model::{MotionModel, Precision};
use mvae::task::Target;
use rand::{Rng, SeedableRng};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let states: usize = args.next().map_or(Ok(500), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    let model = MotionModel::from_bytes(&std::fs::read("assets/mvae.safetensors")?)?;
    let clips = Dataset::load("assets/clips.safetensors".as_ref()).map_err(anyhow::Error::msg)?;
    let mut rng = rand::rngs::SmallRng::seed_from_u64(seed);
    let (mut same, mut top5, mut regrets) = (0, 0, Vec::new());
    for _ in 0..states {
        let pose = clips.frame(rng.random_range(0..clips.num_frames()));
        let root = Root::default();
        let (d, bearing) = (rng.random_range(2.0..8.0f32), rng.random_range(-std::f32::consts::PI..std::f32::consts::PI));
        let mut task = Target::default();
        task.set_target(d * Vec2::new(bearing.sin(), bearing.cos()));
        let rollout_seed = rng.random();
        let run = |p| {
            mpc::rollouts(
                &model,
                pose,
                root,
                &task,
                mpc::Plan { precision: p, ..Default::default() },
                &mut rand::rngs::SmallRng::seed_from_u64(rollout_seed),
            )
            .scores
        };
        let (f, q) = (run(Precision::F32), run(Precision::Int16));
        let argmax = |s: &[f32]| (0..s.len()).filter(|&i| s[i].is_finite()).max_by(|&a, &b| s[a].total_cmp(&s[b]));
        let (Some(bf), Some(bq)) = (argmax(&f), argmax(&q)) else { continue };
        let mut sorted: Vec<f32> = f.iter().copied().filter(|s| s.is_finite()).collect();
        sorted.sort_by(|a, b| b.total_cmp(a));
        same += usize::from(bf == bq);
        top5 += usize::from(f[bq] >= sorted[4.min(sorted.len() - 1)]);
        let spread = sorted[0] - sorted[sorted.len() / 2];
        regrets.push(if spread > 0.0 { (f[bf] - f[bq]) / spread } else { 0.0 });
    }
    regrets.sort_by(f32::total_cmp);
    let n = regrets.len();
    let mean = regrets.iter().sum::<f32>() / n as f32;
    println!(
        "{n} states, N = 200, H = 4: int16 picks the f32 best in {:.1} %, one of the f32 top 5 in {:.1} %",
        100.0 * same as f32 / n as f32,
        100.0 * top5 as f32 / n as f32
    );
    println!(
        "regret (f32 best − f32 score of the int16 pick) / (best − median): mean {mean:.4}, 95th percentile {:.4}, max {:.4}",
        regrets[n * 95 / 100],
        regrets[n - 1]
    );
    Ok(())
}
