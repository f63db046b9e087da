//! Mutation fuzzing of every file reader (issue 14): truncations, byte flips, token swaps and huge
//! counts applied to a valid BVH fixture and to small model, dataset and policy files written here.
//! Each case must give an error or a valid result: never a panic, never a non-finite number in a
//! result. Deterministic (fixed seeds), about 18,000 cases in under a second (release).

mod common;

use common::circle_walk;
use mvae::bvh::Bvh;
use mvae::controller::policy::{Policy, PolicyConfig, PolicyInfo};
use mvae::dataset::Dataset;
use mvae::model::motion_model::MotionModel;
use mvae::model::MvaeConfig;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use std::panic::{catch_unwind, AssertUnwindSafe};
use trainer::import::{import, ImportOptions};
use trainer::ppo::{Ppo, PpoConfig};
use trainer::train::{TrainConfig, Trainer};

/// Numbers a mutation may put where a count, an offset or a value was.
const HOSTILE: [&str; 10] = ["nan", "inf", "-inf", "-1", "0", "1e39", "99999999999999999999", "18446744073709551615", "3.4e38", "-0"];

fn mutate_text(base: &str, rng: &mut SmallRng) -> String {
    let mut tokens: Vec<String> = base.split_inclusive(char::is_whitespace).map(String::from).collect();
    for _ in 0..rng.random_range(1..4) {
        let n = tokens.len();
        match rng.random_range(0..6) {
            0 => tokens.truncate(rng.random_range(0..n)),
            1 => tokens[rng.random_range(0..n)] = format!("{} ", HOSTILE[rng.random_range(0..HOSTILE.len())]),
            2 => tokens.swap(rng.random_range(0..n), rng.random_range(0..n)),
            3 => {
                let t = tokens[rng.random_range(0..n)].clone();
                tokens.insert(rng.random_range(0..n), t);
            }
            4 => {
                tokens.remove(rng.random_range(0..n));
            }
            _ => {
                // A byte flipped somewhere inside a token (kept valid UTF-8: ASCII only).
                let k = rng.random_range(0..n);
                let mut b = tokens[k].clone().into_bytes();
                let i = rng.random_range(0..b.len());
                b[i] = rng.random_range(0x20..0x7f);
                tokens[k] = String::from_utf8(b).unwrap();
            }
        }
        if tokens.is_empty() {
            break;
        }
    }
    tokens.concat()
}

fn mutate_bytes(base: &[u8], rng: &mut SmallRng) -> Vec<u8> {
    let mut b = base.to_vec();
    for _ in 0..rng.random_range(1..4) {
        let n = b.len();
        if n == 0 {
            break;
        }
        match rng.random_range(0..5) {
            0 => b.truncate(rng.random_range(0..n)),
            // The header (its length, then JSON with shapes and offsets) is where counts live.
            1 => {
                let i = rng.random_range(0..n.min(400));
                b[i] = rng.random();
            }
            2 => {
                let i = rng.random_range(0..n);
                b[i] ^= 1 << rng.random_range(0..8);
            }
            3 => {
                let i = rng.random_range(0..n.saturating_sub(8).max(1));
                let v: u64 = [u64::MAX, 1 << 40, 0, 0x7fc0_0000_7fc0_0000][rng.random_range(0..4)]; // NaN pairs too
                let end = (i + 8).min(n);
                b[i..end].copy_from_slice(&v.to_le_bytes()[..end - i]);
            }
            _ => {
                // A digit of the JSON header changed: shapes, offsets and counts grow or shrink.
                let header = 8 + u64::from_le_bytes(b[..8.min(n)].try_into().unwrap_or([0; 8])).min(n as u64 - 8.min(n as u64)) as usize;
                if let Some(i) = (8..header.min(n)).filter(|&i| b[i].is_ascii_digit()).nth(rng.random_range(0..64)) {
                    b[i] = b'0' + rng.random_range(0..10);
                }
            }
        }
    }
    b
}

/// Run `f` on `cases` mutations of `base`; a panic fails the test with the case that caused it.
fn fuzz<T: Clone>(
    name: &str,
    base: T,
    cases: usize,
    seed: u64,
    mutate: impl Fn(&T, &mut SmallRng) -> T,
    check: impl Fn(&T) -> Result<(), String>,
) -> usize {
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut accepted = 0;
    for case in 0..cases {
        let input = mutate(&base, &mut rng);
        match catch_unwind(AssertUnwindSafe(|| check(&input))) {
            Ok(Ok(())) => accepted += 1,
            Ok(Err(_)) => {}
            Err(_) => panic!("{name}: case {case} (seed {seed}) panicked"),
        }
    }
    accepted
}

fn all_finite<'a>(v: impl IntoIterator<Item = &'a f32>) -> bool {
    v.into_iter().all(|x| x.is_finite())
}

#[test]
fn bvh_parser_never_panics_and_accepts_only_finite_motion() {
    let base = circle_walk(4, 100.0);
    seed_corpus("bvh", "walk.bvh", base.as_bytes());
    let accepted = fuzz(
        "bvh",
        base,
        10_000,
        1,
        |b, r| mutate_text(b, r),
        |text| {
            let b = Bvh::parse(text, "fuzz.bvh").map_err(|e| e.to_string())?;
            assert!(all_finite(&b.motion) && b.frame_time.is_finite() && b.frame_time > 0.0, "non-finite numbers in an accepted file");
            assert!(b.joints.iter().all(|j| j.offset.iter().all(|v| v.is_finite())));
            assert_eq!(b.motion.len(), b.num_frames() * b.num_channels);
            Ok(())
        },
    );
    // Some mutations leave a valid file (a value changed to another finite one): the check ran.
    assert!(accepted > 100, "only {accepted} accepted cases");
}

/// A small dataset of the fixture's walk and a small model trained on nothing (fresh weights).
fn small_files() -> (Vec<u8>, Vec<u8>) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("walk.bvh");
    std::fs::write(&path, circle_walk(30, 150.0)).unwrap();
    let data = import(&[path], &ImportOptions::default(), false).unwrap().dataset;
    let cfg = MvaeConfig { latent_size: 4, hidden_size: 16, num_experts: 2, gate_hidden_size: 8, ..MvaeConfig::paper(data.layout.dim()) };
    let trainer = Trainer::new(&data, cfg, TrainConfig { batch_size: 4, shards: 1, ..TrainConfig::default() }).unwrap();
    let (data, model) = (data.to_bytes(), trainer.export_decoder(false));
    seed_corpus("files", "dataset.safetensors", &data);
    seed_corpus("files", "model.safetensors", &model);
    (data, model)
}

/// With `FUZZ_CORPUS=dir` set, the base files are also written to `dir/<target>/` as the seeds
/// of the cargo-fuzz targets (fuzz/; DEVELOPERS.md).
fn seed_corpus(target: &str, name: &str, bytes: &[u8]) {
    if let Ok(dir) = std::env::var("FUZZ_CORPUS") {
        let dir = std::path::Path::new(&dir).join(target);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(name), bytes).unwrap();
    }
}

#[test]
fn dataset_and_model_readers_never_panic_and_accept_only_finite_files() {
    let (dataset, model) = small_files();
    let d = fuzz(
        "dataset",
        dataset,
        4_000,
        2,
        |b, r| mutate_bytes(b, r),
        |bytes| {
            let d = Dataset::from_bytes(bytes).map_err(|e| e.to_string())?;
            assert!(all_finite(&d.frames) && all_finite(&d.norm.mean) && all_finite(&d.norm.std));
            assert!(d.clips.iter().all(|c| c.start < c.end && c.end <= d.num_frames()));
            Ok(())
        },
    );
    let m = fuzz(
        "model",
        model,
        4_000,
        3,
        |b, r| mutate_bytes(b, r),
        |bytes| {
            let m = MotionModel::from_bytes(bytes).map_err(|e| e.to_string())?;
            // A valid model decodes one step from the mean pose to finite numbers.
            let (next, _) = m.decode_slices(mvae::model::Condition::Rows(&vec![0.0; m.pose_size()]), &vec![0.5; m.latent_size()], 1);
            assert!(all_finite(&next), "a loaded model decoded non-finite numbers");
            Ok(())
        },
    );
    assert!(d > 50 && m > 50, "accepted {d} datasets and {m} models");
}

#[test]
fn policy_reader_never_panics() {
    let (_, model) = small_files();
    let model = MotionModel::from_bytes(&model).unwrap();
    let cfg = PolicyConfig { observation: model.frame_size() + 2, action: model.latent_size(), hidden: vec![16, 16] };
    let ppo = Ppo::new(cfg.clone(), PpoConfig { envs: 2, ..PpoConfig::default() }).unwrap();
    let info = PolicyInfo { config: cfg, task: "target".into(), pose: model.frame_size(), decoder: model.file_hash.clone() };
    let bytes = ppo.policy_bytes(&info, &serde_json::json!({"note": "fuzz"}));
    seed_corpus("files", "policy.safetensors", &bytes);
    let accepted = fuzz(
        "policy",
        bytes,
        2_000,
        4,
        |b, r| mutate_bytes(b, r),
        |bytes| {
            let p = Policy::from_bytes(bytes).map_err(|e| e.to_string())?;
            p.info.check("target", 2, model.latent_size(), &model).map_err(|e| e.to_string())?;
            let obs = vec![0.1; p.info.config.observation];
            assert!(all_finite(&p.act(&obs, 1).map_err(|e| e.to_string())?));
            Ok(())
        },
    );
    assert!(accepted > 50, "only {accepted} accepted cases");
}
