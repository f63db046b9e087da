//! PPO pieces on small hand-checked cases and against candle's autograd.

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use mvae::controller::policy::{ActorCritic, Policy, PolicyConfig, PolicyInfo};
use mvae::model::MotionModel;
use mvae::tensor_file::TensorFile;
use trainer::ppo::{advantages_and_returns, gae, log_prob, ppo_gradient, Batch, GradShard, Ppo, PpoConfig};

fn tiny() -> PolicyConfig {
    PolicyConfig { observation: 7, action: 3, hidden: vec![8, 5] }
}

fn numbers(n: usize, seed: f32) -> Vec<f32> {
    (0..n).map(|k| ((k as f32 + 1.0) * 0.37 + seed).sin()).collect()
}

#[test]
fn gae_by_hand() {
    let (g, l) = (0.9f32, 0.5f32);
    let rewards = [1.0, 0.0, 2.0];
    let values = [0.5, 0.2, 0.1, 0.3];
    // Step 1 ends its episode: nothing flows back from step 2 into it.
    let terminal = [false, true, false];
    let d2 = 2.0 + g * 0.3 - 0.1;
    let d1 = 0.0 - 0.2;
    let d0 = 1.0 + g * 0.2 - 0.5;
    let want = [d0 + g * l * d1, d1, d2];
    let got = gae(&rewards, &values, &terminal, g, l);
    for (a, b) in got.iter().zip(want) {
        assert!((a - b).abs() < 1e-6, "{got:?} vs {want:?}");
    }
}

/// Two characters stored frame major: each gets its own column's advantages, the bootstrap from
/// its own value after the last step, and returns = advantage + value.
#[test]
fn advantages_of_interleaved_characters_by_hand() {
    let (g, l) = (0.9f32, 0.5f32);
    // Frames 0 and 1 of characters a and b: [a0, b0, a1, b1]; values one frame longer.
    let rewards = [1.0, 3.0, 2.0, 0.0];
    let values = [0.5, 1.0, 0.2, 0.4, 0.3, 0.7];
    let terminal = [false, true, false, false];
    let (adv, ret) = advantages_and_returns(&rewards, &values, &terminal, 2, g, l);
    let (a1, b1) = (2.0 + g * 0.3 - 0.2, 0.0 + g * 0.7 - 0.4);
    let a0 = 1.0 + g * 0.2 - 0.5 + g * l * a1;
    let b0 = 3.0 - 1.0; // b's episode ended at frame 0: no bootstrap, nothing flows back
    let want = [a0, b0, a1, b1];
    for k in 0..4 {
        assert!((adv[k] - want[k]).abs() < 1e-6 && (ret[k] - (want[k] + values[k])).abs() < 1e-6, "{adv:?} vs {want:?}");
    }
}

#[test]
fn log_prob_of_a_standard_normal() {
    let lp = log_prob(&[0.0, 1.0], &[0.0, 0.0], &[1.0, 1.0]);
    assert!((lp - (-(std::f32::consts::TAU).ln() - 0.5)).abs() < 1e-6);
    // σ = 2 at 0: −ln 2 − ½ ln 2π.
    assert!((log_prob(&[0.0], &[0.0], &[2.0]) - (-(2f32.ln()) - 0.5 * std::f32::consts::TAU.ln())).abs() < 1e-6);
}

/// The clipped surrogate and value loss, and every parameter's gradient, against candle's
/// autograd on the same network and samples, whole and split in two shards; some samples are
/// clipped on each side.
#[test]
fn ppo_gradient_matches_candle_autograd() {
    let cfg = tiny();
    let ppo = Ppo::new(cfg.clone(), PpoConfig { envs: 2, groups: 2, ..PpoConfig::default() }).unwrap();
    let (net, mut params) = (&ppo.net, ppo.params.clone());
    // A non-zero log-std, so σ enters.
    for (k, v) in params[net.log_std..net.log_std + 3].iter_mut().enumerate() {
        *v = 0.2 * k as f32 - 0.3;
    }
    let rows = 6;
    let obs = numbers(rows * 7, 0.3);
    let actions: Vec<f32> = numbers(rows * 3, 1.1).iter().map(|a| a * 0.9).collect();
    let advantages = numbers(rows, 2.0);
    let returns = numbers(rows, 3.0);
    // Old log-probabilities off the current ones by ±0.1 … ±0.5: ratios inside and outside 1 ± 0.2.
    let vm = VarMap::new();
    let m = ActorCritic::new(&cfg, VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu)).unwrap();
    let vars = vm.data().lock().unwrap().clone();
    for e in &net.entries {
        vars[&e.name].set(&Tensor::from_slice(&params[e.range()], e.shape.as_slice(), &Device::Cpu).unwrap()).unwrap();
    }
    let t = |v: &[f32], w: usize| Tensor::from_slice(v, (v.len() / w, w), &Device::Cpu).unwrap();
    let mu = m.action_mean(&t(&obs, 7)).unwrap();
    let mu_v: Vec<f32> = mu.flatten_all().unwrap().to_vec1().unwrap();
    let std: Vec<f32> = params[net.log_std..net.log_std + 3].iter().map(|l| l.exp()).collect();
    let offsets = [0.1, -0.45, 0.5, -0.1, 0.35, -0.3];
    let old: Vec<f32> = (0..rows).map(|i| log_prob(&actions[i * 3..i * 3 + 3], &mu_v[i * 3..i * 3 + 3], &std) + offsets[i]).collect();
    // candle: the same loss.
    let a = t(&actions, 3);
    let log_std = vars["log_std"].as_tensor().unsqueeze(0).unwrap();
    let z = ((&a - &mu).unwrap().broadcast_div(&log_std.exp().unwrap())).unwrap();
    let logp = ((z.sqr().unwrap() * -0.5).unwrap().broadcast_sub(&log_std).unwrap() - 0.918_938_5).unwrap().sum(1).unwrap();
    let ratio = (logp - Tensor::from_slice(&old, rows, &Device::Cpu).unwrap()).unwrap().exp().unwrap();
    let adv = Tensor::from_slice(&advantages, rows, &Device::Cpu).unwrap();
    let surr = (&ratio * &adv).unwrap().minimum(&(ratio.clamp(0.8f32, 1.2f32).unwrap() * &adv).unwrap()).unwrap();
    let value = m.value(&t(&obs, 7)).unwrap();
    let vloss = (value - Tensor::from_slice(&returns, rows, &Device::Cpu).unwrap()).unwrap().sqr().unwrap().mean_all().unwrap();
    let loss = ((surr.mean_all().unwrap() * -1.0).unwrap() + vloss).unwrap();
    let grads = loss.backward().unwrap();
    let clipped = ratio
        .to_vec1::<f32>()
        .unwrap()
        .iter()
        .zip(&advantages)
        .filter(|(r, a)| (**a > 0.0 && **r > 1.2) || (**a < 0.0 && **r < 0.8))
        .count();
    assert!(clipped >= 1 && clipped < rows, "{clipped} of {rows} clipped: the case does not exercise both branches");
    for split in [vec![6], vec![4, 2]] {
        let mut at = 0;
        let mut sum = vec![0f32; net.num_params];
        for &n in &split {
            let mut s = GradShard::new(net);
            let b = Batch {
                obs: &obs[at * 7..(at + n) * 7],
                actions: &actions[at * 3..(at + n) * 3],
                log_probs: &old[at..at + n],
                advantages: &advantages[at..at + n],
                returns: &returns[at..at + n],
            };
            ppo_gradient(net, &params, &mut s, &b, rows, 0.2);
            sum.iter_mut().zip(&s.grad).for_each(|(a, g)| *a += g);
            at += n;
        }
        for e in &net.entries {
            let want: Vec<f32> = grads.get(&vars[&e.name]).unwrap().flatten_all().unwrap().to_vec1().unwrap();
            let got = &sum[e.range()];
            let scale = want.iter().fold(1e-3f32, |m, v| m.max(v.abs()));
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!((g - w).abs() <= 1e-4 * scale + 1e-6, "{} split {split:?}: [{k}] {g} vs candle {w}", e.name);
            }
        }
    }
}

/// Policy files round-trip (the page's mean action equals the trainer's) and refuse another task
/// or decoder.
#[test]
fn policy_files_round_trip_and_mismatches_are_errors() {
    let model = MotionModel::from_bytes(include_bytes!("../../assets/mvae.safetensors")).unwrap();
    let cfg = PolicyConfig { observation: model.frame_size() + 2, action: model.latent_size(), hidden: vec![16, 16] };
    let ppo = Ppo::new(cfg.clone(), PpoConfig { envs: 2, ..PpoConfig::default() }).unwrap();
    let info = PolicyInfo { config: cfg.clone(), task: "target".into(), pose: model.frame_size(), decoder: model.file_hash.clone() };
    let bytes = ppo.policy_bytes(&info, &serde_json::json!({"note": "test"}));
    let p = Policy::from_bytes(&bytes).unwrap();
    assert_eq!(p.info, info);
    p.info.check("target", 2, model.latent_size(), &model).unwrap();
    assert!(p.info.check("joystick", 2, model.latent_size(), &model).unwrap_err().to_string().contains("target task"));
    let other = PolicyInfo { decoder: "0123456789abcdef".into(), ..info.clone() };
    assert!(other.check("target", 2, model.latent_size(), &model).unwrap_err().to_string().contains("decoder"));
    // A file whose observation is not the task's: refused before any step could index past it.
    let wide = PolicyInfo { config: PolicyConfig { observation: cfg.observation + 1, ..cfg.clone() }, ..info.clone() };
    assert!(wide.check("target", 2, model.latent_size(), &model).unwrap_err().to_string().contains("observes"));
    // A checkpoint whose settings no run can have (no frames per episode, a discount above 1): an
    // error before anything is divided or allocated.
    let ckpt = ppo.checkpoint_bytes(&info, &serde_json::json!({}));
    let f = TensorFile::from_bytes(&ckpt).unwrap();
    for (key, value) in
        [("episode_frames", serde_json::json!(0)), ("gamma", serde_json::json!(2.0)), ("envs", serde_json::json!(1u64 << 40))]
    {
        let mut w = mvae::tensor_file::TensorFileWriter::copy_of(&f);
        let mut settings: serde_json::Value = serde_json::from_str(f.meta("ppo").unwrap()).unwrap();
        settings[key] = value;
        w.meta("ppo", settings.to_string());
        let e = Ppo::resume(&w.to_bytes()).err().expect("absurd settings").to_string();
        assert!(e.contains(key), "{e}");
    }
    let obs = numbers(3 * cfg.observation, 0.7);
    let got = p.act(&obs, 3).unwrap();
    let mut a = trainer::mlp::Activations::default();
    ppo.net.actor.forward(&ppo.params, &obs, 3, &mut a);
    let want: Vec<f32> = a.output().iter().map(|x| x.tanh()).collect();
    assert_eq!(got.len(), want.len());
    assert!(got.iter().zip(&want).all(|(g, w)| (g - w).abs() < 1e-5), "{got:?} vs {want:?}");
    assert!(Policy::from_bytes(&bytes[..bytes.len() / 2]).is_err());
    assert!(Policy::from_bytes(include_bytes!("../../assets/mvae.safetensors")).is_err(), "a model is not a policy");
    // `--init`: a new run from the file has its parameters (and its widths, whatever the config says),
    // Adam at its start.
    let (warm, warm_info) = Ppo::from_policy(&bytes, PpoConfig { envs: 2, seed: 99, hidden: vec![4], ..PpoConfig::default() }).unwrap();
    assert_eq!(warm_info, info);
    assert_eq!((warm.params.as_slice(), warm.cfg.hidden.as_slice(), warm.update), (ppo.params.as_slice(), [16, 16].as_slice(), 0));
    assert!(
        Ppo::new(cfg, PpoConfig { envs: 2, seed: 99, ..PpoConfig::default() }).unwrap().params != ppo.params,
        "another seed, other init"
    );
}

/// PPO's update improves the return of a toy task: one-step episodes (a contextual bandit) whose
/// reward −(a − 0.5·o₀)² wants the action to follow the first observation.
#[test]
fn ppo_improves_the_return_of_a_toy_task() {
    use rand::{Rng, SeedableRng};
    let cfg = PolicyConfig { observation: 2, action: 1, hidden: vec![16, 16] };
    let mut ppo = Ppo::new(cfg, PpoConfig { epochs: 4, minibatch: 256, lr: 3e-3, lr_min: 3e-3, ..PpoConfig::default() }).unwrap();
    let mut rng = rand::rngs::SmallRng::seed_from_u64(9);
    let reward = |o: &[f32], a: f32| -(a - 0.5 * o[0]).powi(2);
    let obs: Vec<f32> = (0..2048).map(|_| rng.random_range(-1.0..1.0)).collect();
    // The mean action's return on fixed observations.
    let score = |ppo: &Ppo| {
        let mut a = trainer::mlp::Activations::default();
        ppo.net.actor.forward(&ppo.params, &obs, 1024, &mut a);
        (0..1024).map(|i| reward(&obs[2 * i..2 * i + 2], a.output()[i].tanh())).sum::<f32>() / 1024.0
    };
    let before = score(&ppo);
    for _ in 0..30 {
        let mut r = trainer::ppo::Rollout { rows: 1024, ..Default::default() };
        let std = ppo.params[ppo.net.log_std].exp();
        let (mut a, mut v) = (trainer::mlp::Activations::default(), trainer::mlp::Activations::default());
        r.obs = (0..2048).map(|_| rng.random_range(-1.0..1.0)).collect();
        ppo.net.actor.forward(&ppo.params, &r.obs, 1024, &mut a);
        ppo.net.critic.forward(&ppo.params, &r.obs, 1024, &mut v);
        for i in 0..1024 {
            let mu = a.output()[i].tanh();
            let mut act = [0.0];
            r.log_probs.push(trainer::ppo::sample_action(&[mu], &[std], &mut rng, &mut act));
            let act = act[0];
            r.actions.push(act);
            let ret = reward(&r.obs[2 * i..2 * i + 2], act);
            r.returns.push(ret);
            r.advantages.push(ret - v.output()[i]);
        }
        let m = r.advantages.iter().sum::<f32>() / 1024.0;
        r.advantages.iter_mut().for_each(|x| *x -= m);
        ppo.optimise(&r);
        ppo.update += 1;
    }
    let after = score(&ppo);
    eprintln!("toy task: mean-action return {before} → {after}");
    assert!(after > 0.5 * before && after > -0.02, "mean-action return {before} → {after}");
}

/// `train-policy --init` starts from a policy file's weights and records it; a `--resume` of
/// that run keeps the record and ends with the weights of the same run made without a stop.
#[test]
fn a_run_from_a_policy_file_records_where_it_started() {
    use clap::Parser;
    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: trainer::train_policy::TrainPolicyArgs,
    }
    let dir = tempfile::tempdir().unwrap();
    let asset = |f: &str| format!("{}/../assets/{f}", env!("CARGO_MANIFEST_DIR"));
    let file = |f: &str| dir.path().join(f).to_str().unwrap().to_string();
    let train = |name: &str, frames: &str, extra: &[&str]| {
        let (out, export) = (file(&format!("{name}.ckpt.safetensors")), file(&format!("{name}.safetensors")));
        let (mvae, clips) = (asset("mvae.safetensors"), asset("clips.safetensors"));
        let mut argv = vec!["train-policy", "--task", "target", "--mvae", &mvae, "--dataset", &clips];
        argv.extend(["--out", &out, "--export", &export, "--envs", "2", "--hidden", "16,16", "--frames", frames]);
        argv.extend(extra);
        trainer::train_policy::run(Cli::parse_from(argv).args).unwrap();
        let bytes = std::fs::read(&export).unwrap();
        (Policy::from_bytes(&bytes).unwrap().training.unwrap(), bytes)
    };
    // A Target run may export where a Maze will read its low level: only the Maze reads it.
    let a = file("a.safetensors");
    let (first, first_bytes) = train("a", "2400", &["--low-level", &a]);
    assert!(first.get("init").is_none());
    let (warm, _) = train("b", "2400", &["--init", &a, "--hidden", "8"]);
    assert_eq!((warm["updates"].as_u64(), warm["init"]["frames"].as_u64()), (Some(1), Some(2400)), "{warm}");
    assert_eq!(warm["ppo"]["hidden"], serde_json::json!([16, 16]), "the widths are the file's");
    let (resumed, resumed_bytes) = train("b", "4800", &["--resume"]);
    assert_eq!((resumed["updates"].as_u64(), &resumed["init"]), (Some(2), &warm["init"]));
    assert_ne!(first_bytes, resumed_bytes);
    let (_, straight_bytes) = train("c", "4800", &["--init", &a, "--hidden", "8"]);
    let tensors = |b: &[u8]| {
        let mut t: Vec<(String, Vec<f32>)> = TensorFile::from_bytes(b).unwrap().f32s.into_iter().map(|(k, a)| (k, a.data)).collect();
        t.sort_by(|x, y| x.0.cmp(&y.0));
        t
    };
    let (resumed, straight) = (tensors(&resumed_bytes), tensors(&straight_bytes));
    assert!(!resumed.is_empty() && resumed == straight, "a resumed run's weights differ from an uninterrupted run's");
}
