//! Soak run of the random walk (issue 14): characters driven by prior samples for many frames
//! with the divergence guard, as the page's random-walk cell runs them; prints the resets and the
//! process's resident memory every tenth of the run, so a leak or a panic shows.
//!
//! `cargo run --release -p trainer --example soak -- [frames, 100000] [characters, 64]`

use mvae::character::Root;
use mvae::controller::Characters;
use mvae::dataset::Dataset;
use mvae::model::MotionModel;
use rand::rngs::SmallRng;
use rand::SeedableRng;

/// Resident set size in MiB (Linux), or NaN where /proc is missing.
fn rss_mib() -> f64 {
    let pages = std::fs::read_to_string("/proc/self/statm").ok().and_then(|s| s.split_whitespace().nth(1)?.parse::<f64>().ok());
    pages.map_or(f64::NAN, |p| p * 4096.0 / (1024.0 * 1024.0))
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<usize>());
    let frames = args.next().transpose()?.unwrap_or(100_000);
    let n = args.next().transpose()?.unwrap_or(64);
    let model = MotionModel::from_bytes(&std::fs::read("assets/mvae.safetensors")?)?;
    let clips = Dataset::from_bytes(&std::fs::read("assets/clips.safetensors")?)?;
    let start = clips.frame(clips.clips[0].mid_motion()).to_vec();
    let mut chars = Characters::new(&model, &vec![&start[..]; n], vec![Root::default(); n]);
    let mut rng = SmallRng::seed_from_u64(1);
    let (mut resets, t0) = (0usize, std::time::Instant::now());
    println!("{n} characters × {frames} frames; RSS at the start {:.1} MiB", rss_mib());
    for f in 1..=frames {
        chars.random_walk_step(&model, &mut rng);
        resets += (0..n).filter(|&i| chars.restart_if_diverged(&model, i, &start)).count();
        if f % (frames / 10).max(1) == 0 {
            let per_100k = resets as f64 / (f * n) as f64 * 1e5;
            println!(
                "frame {f:>7}: {resets} resets ({per_100k:.1} per 100k character-frames), RSS {:.1} MiB, {:.0} s",
                rss_mib(),
                t0.elapsed().as_secs_f32()
            );
        }
    }
    Ok(())
}
