//! How reliably the paper's sampling-based controller (N = 200, H = 4) approaches and reaches a
//! target placed at a given distance and bearing from the MPC cell's start state (the page's reset
//! pose).
//! The browser test aims where this says the planner is reliable.
//!
//! cargo run --release -p trainer --example mpc_approach -- [distance_m] [bearings_rad,...] [trials] [f32|int16]
//! A trial approaches when the character gets 1 m closer within 300 control steps (10 s), and
//! reaches when it comes within the reach radius (2 ft) within 600 (20 s, the browser test's wait).
//! A trial whose character diverges (the page would reset it where it stood) ends there, counted.
//! The fourth argument is the rollouts' arithmetic (the applied step is f32 either way).

use glam::Vec2;
use mvae::character::Root;
use mvae::controller::{mpc, Characters};
use mvae::dataset::Dataset;
use mvae::divergence::character_diverged;
use mvae::model::{MotionModel, Precision};
use mvae::task::Target;
use rand::SeedableRng;

const APPROACH_STEPS: usize = 300;
const REACH_STEPS: usize = 600;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let distance: f32 = args.next().map_or(Ok(5.0), |s| s.parse())?;
    let list = |s: String| s.split(',').map(str::parse).collect::<Result<Vec<f32>, _>>();
    let bearings = list(args.next().unwrap_or("0.35,-0.35,0.7,-0.7".into()))?;
    let trials: u64 = args.next().map_or(Ok(30), |s| s.parse())?;
    let precision = match args.next().as_deref() {
        None | Some("f32") => Precision::F32,
        Some("int16") => Precision::Int16,
        Some(p) => anyhow::bail!("precision `{p}`: f32 or int16"),
    };
    let model = MotionModel::from_bytes(&std::fs::read("assets/mvae.safetensors")?)?;
    let clips = Dataset::load("assets/clips.safetensors".as_ref()).map_err(anyhow::Error::msg)?;
    let pose = clips.frame(clips.clips[0].mid_motion());
    for &bearing in &bearings {
        let (mut approached, mut reached, mut diverged) = (Vec::new(), Vec::new(), 0);
        for seed in 0..trials {
            let mut rng = rand::rngs::SmallRng::seed_from_u64(seed);
            let mut chars = Characters::new(&model, &[pose], vec![Root::default()]);
            let r = chars.roots[0];
            let mut task = Target::default();
            task.set_target(r.position + distance * Vec2::new((r.heading + bearing).sin(), (r.heading + bearing).cos()));
            let d0 = task.distance(&r);
            let mut closer = None;
            for step in 1..=REACH_STEPS {
                let planned = mpc::control_step(&model, &mut chars, &task, mpc::Plan { precision, ..Default::default() }, &mut rng);
                if planned.is_err() || character_diverged(&model.info.skeleton, &model.info.layout, chars.pose(0), &chars.roots[0]) {
                    diverged += 1;
                    break;
                }
                if closer.is_none() && task.distance(&chars.roots[0]) <= d0 - 1.0 {
                    closer = Some(step);
                }
                if task.reached(&chars.roots[0]) {
                    reached.push(step);
                    break;
                }
            }
            approached.extend(closer.filter(|&s| s <= APPROACH_STEPS));
        }
        let median = |v: &mut Vec<usize>| {
            v.sort();
            v.get(v.len() / 2).map_or("-".into(), |s| format!("{:.1} s", *s as f32 / 30.0))
        };
        println!(
            "target {distance} m at {bearing:+.2} rad: approached in {}/{trials} (median {}), reached in {}/{trials} (median {}), \
             diverged in {diverged}",
            approached.len(),
            median(&mut approached),
            reached.len(),
            median(&mut reached)
        );
    }
    Ok(())
}
