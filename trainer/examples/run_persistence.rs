//! How long random walks that start in a run keep running (docs/mvae-training.md, "Motion range"):
//! from every clip of a dataset (e.g. an import of the run clips only), started at 5 %, 33 % and
//! 66 % of the clip, with the latent z ~ N(0, I) scaled by 0 (the decoder's mean motion) and 1;
//! prints the share of walks faster than 2 m/s after each number of frames.
//!
//! `cargo run --release -p trainer --example run_persistence -- MODEL DATASET`

use mvae::character::Root;
use mvae::controller::{random_latents, Characters};
use mvae::dataset::Dataset;
use mvae::model::MotionModel;
use mvae::task::FPS;
use rand::rngs::SmallRng;
use rand::SeedableRng;

const RUNNING_SPEED: f32 = 2.0;
const REPORT_AT: [usize; 8] = [30, 60, 90, 120, 150, 240, 450, 900];

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [model, dataset] = &args[..] else { anyhow::bail!("usage: run_persistence MODEL DATASET") };
    let model = MotionModel::from_bytes(&std::fs::read(model)?)?;
    let d = Dataset::from_bytes(&std::fs::read(dataset)?)?;
    for (part, scale) in [(0.05f32, 0.0f32), (0.33, 0.0), (0.66, 0.0), (0.05, 1.0), (0.33, 1.0), (0.66, 1.0)] {
        let starts: Vec<usize> = d.clips.iter().map(|c| c.start + (c.len() as f32 * part) as usize).collect();
        let poses: Vec<&[f32]> = starts.iter().map(|&i| d.frame(i)).collect();
        let mut chars = Characters::new(&model, &poses, vec![Root::default(); poses.len()]);
        let mut rng = SmallRng::seed_from_u64(3);
        let mut line = format!("start {:>2.0} % into the clip, z × {scale}:", 100.0 * part);
        for f in 1..=*REPORT_AT.last().unwrap() {
            let z: Vec<f32> = random_latents(&mut rng, poses.len() * model.latent_size()).iter().map(|v| v * scale).collect();
            chars.step(&model, &z);
            if REPORT_AT.contains(&f) {
                let running =
                    (0..poses.len()).filter(|&i| glam::Vec2::new(chars.pose(i)[0], chars.pose(i)[1]).length() * FPS > RUNNING_SPEED);
                line += &format!("  {f}: {:.0} %", 100.0 * running.count() as f32 / poses.len() as f32);
            }
        }
        println!("{line}");
    }
    Ok(())
}
