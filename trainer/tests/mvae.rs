//! MVAE model and training on tiny models and a synthetic dataset.

use candle_core::{DType, Device, Tensor};
use mvae::dataset::{Clip, Dataset};
use mvae::model::mvae::MvaeOutput;
use mvae::model::MotionModel;
use mvae::model::{losses, DecoderShape, MvaeConfig};
use mvae::pose::PoseLayout;
use mvae::skeleton::Skeleton;
use mvae::tensor_file::{TensorFile, TensorFileWriter};
use trainer::train::{init_mvae, TrainConfig, Trainer};

fn tiny_config(frame_size: usize) -> MvaeConfig {
    MvaeConfig { latent_size: 4, hidden_size: 16, num_experts: 3, gate_hidden_size: 8, ..MvaeConfig::paper(frame_size) }
}

/// [`tiny_config`] with two motion types: the pose representation is the features and a one-hot of two.
fn typed_config(frame_size: usize) -> MvaeConfig {
    MvaeConfig { motion_types: vec!["locomotion".into(), "back".into()], ..tiny_config(frame_size) }
}

/// Two clips of a smooth periodic "pose" with one joint (F = 15).
fn synthetic() -> Dataset {
    let layout = PoseLayout::new(1);
    let skeleton = Skeleton { names: vec!["Hips".into()], parents: vec![-1], bone_lengths: vec![0.0], rig: None };
    let clip = |name: &str, phase: f32| {
        let rows =
            (0..120).map(|t| (0..layout.dim()).map(|k| ((t as f32 * 0.2 + phase) * (1.0 + k as f32 * 0.1)).sin()).collect()).collect();
        (Clip { name: name.into(), start: 0, end: 0, content: None, style: None, mirrored: false, sources: vec![], trimmed: 0 }, rows)
    };
    Dataset::new(layout, skeleton, vec![clip("a", 0.0), clip("b", 1.3)], 30.0)
}

fn train_cfg(epochs: [usize; 3]) -> TrainConfig {
    TrainConfig { epochs, batch_size: 16, rollout: 4, lr: 1e-3, rollouts_per_epoch: Some(64), ..TrainConfig::default() }
}

#[test]
fn shapes_and_gate_is_a_distribution() {
    let cfg = tiny_config(15);
    let (_, m) = init_mvae(&cfg, &DecoderShape::of(&cfg), 3, DType::F32).unwrap();
    let prev = Tensor::randn(0f32, 1.0, (5, 15), &Device::Cpu).unwrap();
    let cur = Tensor::randn(0f32, 1.0, (5, 15), &Device::Cpu).unwrap();
    let (mu, logvar) = m.encoder.forward(&prev, &cur).unwrap();
    assert_eq!((mu.dims(), logvar.dims()), (&[5, 4][..], &[5, 4][..]));
    let (out, gate) = m.decoder.forward(&prev, &mu).unwrap();
    assert_eq!((out.dims(), gate.dims()), (&[5, 15][..], &[5, 3][..]));
    for s in gate.sum(1).unwrap().to_vec1::<f32>().unwrap() {
        assert!((s - 1.0).abs() < 1e-5);
    }
}

#[test]
fn gradients_match_finite_differences() {
    let cfg = tiny_config(15);
    let (vm, m) = init_mvae(&cfg, &DecoderShape::of(&cfg), 3, DType::F64).unwrap();
    let prev = Tensor::randn(0f64, 1.0, (3, 15), &Device::Cpu).unwrap();
    let cur = Tensor::randn(0f64, 1.0, (3, 15), &Device::Cpu).unwrap();
    let eps = Tensor::randn(0f64, 1.0, (3, 4), &Device::Cpu).unwrap();
    let loss = || {
        let out = m.forward(&prev, &cur, &eps).unwrap();
        let (r, k) = losses(&out, &cur).unwrap();
        (r + (k * 0.2).unwrap()).unwrap()
    };
    let grads = loss().backward().unwrap();
    let vars = vm.data().lock().unwrap().clone();
    let mut nonzero = 0;
    for name in ["encoder.fc1.weight", "encoder.mu.bias", "decoder.gate.0.weight", "decoder.experts.1.weight", "decoder.experts.2.bias"] {
        let var = &vars[name];
        let g: Vec<f64> = grads.get(var).unwrap().flatten_all().unwrap().to_vec1().unwrap();
        let base: Vec<f64> = var.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
        for k in [0, base.len() / 2, base.len() - 1] {
            let h = 1e-6;
            let mut bumped = base.clone();
            bumped[k] += h;
            var.set(&Tensor::from_vec(bumped.clone(), var.dims(), &Device::Cpu).unwrap()).unwrap();
            let up = loss().to_scalar::<f64>().unwrap();
            bumped[k] -= 2.0 * h;
            var.set(&Tensor::from_vec(bumped, var.dims(), &Device::Cpu).unwrap()).unwrap();
            let down = loss().to_scalar::<f64>().unwrap();
            var.set(&Tensor::from_vec(base.clone(), var.dims(), &Device::Cpu).unwrap()).unwrap();
            let fd = (up - down) / (2.0 * h);
            assert!((fd - g[k]).abs() <= 1e-5 + 1e-4 * fd.abs(), "{name}[{k}]: autograd {} vs finite difference {fd}", g[k]);
            nonzero += usize::from(g[k].abs() > 1e-6);
        }
    }
    // Agreement of zeros proves nothing: most of the 15 checked gradients must be non-zero.
    assert!(nonzero >= 12, "only {nonzero} of 15 checked gradients are non-zero");
}

/// A decoder unlike the paper's, to show that every form follows its shape: a gate of two layers
/// of its own width, the condition also entering the second expert layer, a fourth expert layer
/// reading the previous one alone.
fn changed_shape(cfg: &MvaeConfig) -> DecoderShape {
    use mvae::model::{Activation::*, LayerShape, Part, Part::*};
    let layer = |inputs: &[Part], outputs, activation| LayerShape { inputs: inputs.to_vec(), outputs, activation };
    let mut s = DecoderShape::of(cfg);
    s.gate = vec![layer(&[Condition, Latent], 5, Elu), layer(&[Previous], cfg.num_experts, Softmax)];
    s.expert_layers[1].inputs = vec![Latent, Previous, Condition];
    s.expert_layers.insert(2, layer(&[Previous], 7, Elu));
    s
}

/// The written-out backward pass against candle's autograd on the same model and batch, whole and
/// split into two shards, for the paper's decoder, for [`changed_shape`] and with motion types.
#[test]
fn backprop_matches_candle_autograd() {
    for cfg in [tiny_config(15), typed_config(15)] {
        backprop_matches_candle_autograd_for(&cfg, DecoderShape::of(&cfg));
        backprop_matches_candle_autograd_for(&cfg, changed_shape(&cfg));
    }
}

fn backprop_matches_candle_autograd_for(cfg: &MvaeConfig, shape: DecoderShape) {
    use trainer::backprop::{forward_backward, Batch, Net, Shard};
    let (entries, params) = trainer::train::init_params(cfg, &shape, 7).unwrap();
    let (rows, beta) = (5, 0.7);
    let randn = |n: usize, seed: u64| -> Vec<f32> {
        use rand::{Rng, SeedableRng};
        let mut r = rand::rngs::SmallRng::seed_from_u64(seed);
        (0..n).map(|_| r.random::<f32>() * 2.0 - 1.0).collect()
    };
    let x = cfg.pose_size();
    let (prev, cur, eps) = (randn(rows * x, 1), randn(rows * x, 2), randn(rows * 4, 3));
    // candle: the same initialisation as a candle model.
    let (vm, m) = init_mvae(cfg, &shape, 7, DType::F32).unwrap();
    let vars = vm.data().lock().unwrap().clone();
    assert_eq!(vars.len(), entries.len());
    for e in &entries {
        assert_eq!(vars[&e.name].flatten_all().unwrap().to_vec1::<f32>().unwrap(), params[e.range()], "{}", e.name);
    }
    let t = |v: &[f32], w: usize| Tensor::from_slice(v, (rows, w), &Device::Cpu).unwrap();
    let out = m.forward(&t(&prev, x), &t(&cur, x), &t(&eps, 4)).unwrap();
    let (recon, kl) = losses(&out, &t(&cur, x)).unwrap();
    let grads = (&recon + (&kl * beta as f64).unwrap()).unwrap().backward().unwrap();
    let net = Net::new(cfg, shape, &entries).unwrap();
    for split in [vec![5], vec![3, 2]] {
        let mut at = 0;
        let mut shards = Vec::new();
        for &n in &split {
            let mut s = Shard::new(&net, n, params.len());
            let batch = Batch { prev: &prev[at * x..(at + n) * x], cur: &cur[at * x..(at + n) * x], eps: &eps[at * 4..(at + n) * 4] };
            forward_backward(&net, &params, &mut s, &batch, rows, beta);
            at += n;
            shards.push(s);
        }
        let sum = |f: &dyn Fn(&Shard) -> f64| shards.iter().map(f).sum::<f64>() / rows as f64;
        let (r, k) = (recon.to_scalar::<f32>().unwrap() as f64, kl.to_scalar::<f32>().unwrap() as f64);
        assert!((sum(&|s| s.recon_sum) - r).abs() < 1e-5 * r.abs().max(1.0), "recon {} vs {r}", sum(&|s| s.recon_sum));
        assert!((sum(&|s| s.kl_sum) - k).abs() < 1e-5 * k.abs().max(1.0), "kl {} vs {k}", sum(&|s| s.kl_sum));
        for e in &entries {
            let want: Vec<f32> = grads.get(&vars[&e.name]).unwrap().flatten_all().unwrap().to_vec1().unwrap();
            let scale = want.iter().fold(0f32, |a, b| a.max(b.abs()));
            assert!(scale > 0.0, "{} has no gradient in candle", e.name);
            for (i, w) in want.iter().enumerate() {
                let got: f32 = shards.iter().map(|s| s.grad[e.offset + i]).sum();
                assert!((got - w).abs() <= 1e-4 * scale, "{}[{i}] split {split:?}: {got} vs candle {w}", e.name);
            }
        }
    }
}

/// The inference kernels against candle's decoder on the same weights, for the paper's decoder
/// and for [`changed_shape`]: whole poses, gates and the root-velocity shortcut, each row's own
/// condition and one shared by all.
#[test]
fn fast_decoders_match_candle_for_any_shape() {
    use mvae::model::fast_decoder::{GemmLayer, Layer, PackedLayer};
    use mvae::model::{Condition, FastDecoder};
    fn check<L: Layer>(cfg: &MvaeConfig, shape: &DecoderShape) {
        let (_, m) = init_mvae(cfg, shape, 5, DType::F32).unwrap();
        let fast = FastDecoder::<L>::new(&m.decoder).unwrap();
        let (b, f, z) = (7, cfg.pose_size(), cfg.latent_size);
        let prev = Tensor::randn(0f32, 1.0, (b, f), &Device::Cpu).unwrap();
        let shared = Tensor::randn(0f32, 1.0, (1, f), &Device::Cpu).unwrap();
        let zs = Tensor::randn(0f32, 1.0, (b, z), &Device::Cpu).unwrap();
        let flat = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let zv = flat(&zs);
        for (cond, t) in [(flat(&prev), prev.clone()), (flat(&shared), shared.broadcast_as((b, f)).unwrap().contiguous().unwrap())] {
            let c = if cond.len() == f { Condition::Shared(&cond) } else { Condition::Rows(&cond) };
            let (want, want_g) = m.decoder.forward(&t, &zs).unwrap();
            let (got, got_g) = fast.forward(c, &zv, b);
            let worst = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
            let want = flat(&want);
            assert_eq!((got.len(), got_g.len()), (b * f, b * cfg.num_experts));
            assert!(worst(&got, &want) < 1e-4 && worst(&got_g, &flat(&want_g)) < 1e-5, "{:?}", shape.expert_layers.len());
            let roots: Vec<f32> = want.chunks_exact(f).flat_map(|p| p[..3].to_vec()).collect();
            assert!(worst(&fast.root_velocities(c, &zv, b), &roots) < 1e-4);
        }
    }
    for cfg in [tiny_config(15), typed_config(15)] {
        for shape in [DecoderShape::of(&cfg), changed_shape(&cfg)] {
            check::<PackedLayer>(&cfg, &shape);
            check::<GemmLayer>(&cfg, &shape);
        }
    }
}

/// The motion type is part of the pose representation the model reads and predicts: clip `b` is
/// clip `a` played backwards (the same poses, the other way), typed `back`. Trained, the mean
/// latent (z = 0) steps a pose forwards in the first type and backwards when `back` is forced, in
/// the trainer's export read as the page reads it; once the forced steps are over the model's
/// own prediction keeps it in `back` (as the data does), and one never forced stays forwards.
#[test]
fn a_typed_model_steps_each_way_its_type_says() {
    use mvae::character::Root;
    use mvae::controller::Characters;
    let a = synthetic();
    let rows: Vec<Vec<f32>> = (a.clips[0].start..a.clips[0].end).map(|i| a.frame(i).to_vec()).collect();
    let back: Vec<Vec<f32>> = rows.iter().rev().cloned().collect();
    let clip = |name: &str| Clip { name: name.into(), ..a.clips[0].clone() };
    let d = Dataset::new(a.layout, a.skeleton.clone(), vec![(clip("a"), rows.clone()), (clip("b"), back)], 30.0)
        .with_clip_types(vec!["locomotion".into(), "back".into()], &[0, 1]);
    let cfg = TrainConfig { rollouts_per_epoch: Some(512), lr: 3e-3, ..train_cfg([20, 0, 0]) };
    let mut t = Trainer::new(&d, typed_config(15), cfg).unwrap();
    while t.epoch < t.cfg.total_epochs() {
        t.run_epoch(|_, _, _, _| {}).unwrap();
    }
    let model = MotionModel::from_bytes(&t.export_decoder(false)).unwrap();
    assert_eq!(model.info.config.motion_types, ["locomotion", "back"]);
    let dist = |p: &[f32], q: &[f32]| p.iter().zip(q).map(|(a, b)| (a - b).powi(2)).sum::<f32>();
    for frame in [30, 60, 90] {
        let poses: Vec<&[f32]> = vec![&rows[frame]; 2];
        let mut chars = Characters::new(&model, &poses, vec![Root::default(); 2]);
        chars.force_motion_type(1, 1, 1);
        chars.step(&model, &[0.0; 8]);
        let (fwd, bwd) = (chars.pose(0), chars.pose(1));
        assert!(dist(fwd, &rows[frame + 1]) < dist(fwd, &rows[frame - 1]), "frame {frame}: type 0 does not step forwards");
        assert!(dist(bwd, &rows[frame - 1]) < dist(bwd, &rows[frame + 1]), "frame {frame}: type 1 does not step backwards");
    }
    let nearest = |p: &[f32]| (0..rows.len()).min_by(|&a, &b| dist(p, &rows[a]).total_cmp(&dist(p, &rows[b]))).unwrap();
    let poses: Vec<&[f32]> = vec![&rows[60]; 2];
    let mut chars = Characters::new(&model, &poses, vec![Root::default(); 2]);
    chars.force_motion_type(1, 1, 3);
    let mut seen = vec![];
    for _ in 0..6 {
        chars.step(&model, &[0.0; 8]);
        seen.push((nearest(chars.pose(0)), nearest(chars.pose(1)), chars.motion_type(0), chars.motion_type(1), chars.forced_steps(1)));
    }
    let forced: Vec<usize> = seen.iter().map(|s| s.4).collect();
    assert_eq!(forced, [2, 1, 0, 0, 0, 0], "{seen:?}");
    assert!(seen.iter().all(|s| s.2 == 0 && s.3 == 1), "types: {seen:?}");
    // Each of the six steps moves on by a frame of the clip; an autoregressive step lags now and then.
    let moving = seen.windows(2).all(|w| w[1].0 >= w[0].0 && w[1].1 <= w[0].1);
    assert!(moving && seen[5].0 >= 63 && seen[5].1 <= 57, "one forwards, the other backwards: {seen:?}");
    // eval-mvae's walks held in one type stay in it, and report the mix they were in.
    use trainer::eval::{evaluate, EvalOptions};
    let walks = |hold_type| EvalOptions {
        starts: 2,
        frames: 40,
        diversity_starts: 1,
        diversity_walks: 2,
        diversity_frames: 5,
        hold_type,
        ..Default::default()
    };
    for (t, name) in [(0, "locomotion"), (1, "back")] {
        let v = evaluate(&model, &d, &walks(Some(t))).unwrap();
        assert_eq!((v["motion_type_held"].as_str(), v["walk_frames_by_motion_type"][name].as_f64()), (Some(name), Some(1.0)), "{v}");
    }
    let free = evaluate(&model, &d, &walks(None)).unwrap();
    let shares: f64 = ["locomotion", "back"].iter().map(|t| free["walk_frames_by_motion_type"][*t].as_f64().unwrap()).sum();
    assert!((shares - 1.0).abs() < 1e-9 && free["motion_type_held"].is_null(), "{free}");
    assert!(evaluate(&model, &d, &walks(Some(2))).unwrap_err().to_string().contains("2 types"));
    // A model's types must be the dataset's.
    let other = MvaeConfig { motion_types: vec!["locomotion".into(), "kick".into()], ..tiny_config(15) };
    assert!(Trainer::new(&d, other, train_cfg([1, 0, 0])).err().expect("other types").to_string().contains("motion types"));
}

#[test]
fn training_lowers_the_loss() {
    let d = synthetic();
    let cfg = TrainConfig { rollouts_per_epoch: Some(256), lr: 3e-3, ..train_cfg([4, 1, 1]) };
    let mut t = Trainer::new(&d, tiny_config(15), cfg).unwrap();
    let first = t.run_epoch(|_, _, _, _| {}).unwrap();
    let mut stats = vec![first];
    while t.epoch < t.cfg.total_epochs() {
        stats.push(t.run_epoch(|_, _, _, _| {}).unwrap());
    }
    let supervised_end = stats[3];
    assert!(supervised_end.recon < 0.5 * first.recon, "recon {} → {}", first.recon, supervised_end.recon);
    assert_eq!(stats[0].p, 1.0, "starts supervised");
    assert_eq!(stats[5].p, 0.0, "ends autoregressive");
}

/// The scheduled-sampling ramp (paper §3.4): p = 1 through the supervised phase, falling linearly
/// over every step of the ramp, 0 after; the learning rate decays linearly to zero over the run.
#[test]
fn schedule_ramps_p_linearly_and_decays_the_learning_rate() {
    let d = synthetic();
    let t = Trainer::new(&d, tiny_config(15), train_cfg([2, 3, 1])).unwrap();
    let per = t.batches_per_epoch() * t.cfg.rollout;
    assert_eq!(per, 64 / 16 * 4);
    for it in [0, per / 2, per - 1] {
        assert_eq!(t.ground_truth_probability(1, it), 1.0);
        assert_eq!(t.ground_truth_probability(5, it), 0.0);
    }
    let ramp: Vec<f32> = (2..5).flat_map(|e| (0..per).map(move |i| (e, i))).map(|(e, i)| t.ground_truth_probability(e, i)).collect();
    assert_eq!(ramp[0], 1.0);
    for (k, p) in ramp.iter().enumerate() {
        let want = 1.0 - k as f32 / ramp.len() as f32;
        assert!((p - want).abs() < 1e-6, "ramp step {k}: p {p}, want {want}");
    }
    let total = t.cfg.total_epochs() * per;
    assert_eq!(t.learning_rate(0), t.cfg.lr);
    assert!((t.learning_rate(total / 2) - t.cfg.lr / 2.0).abs() < 1e-9);
    assert!((t.learning_rate(total - 1) - t.cfg.lr / total as f32).abs() < 1e-9);
}

/// The coin flip follows p: every step conditions on the ground truth while supervised, none
/// when autoregressive, and about the mean of p during the ramp.
#[test]
fn scheduled_sampling_takes_the_ground_truth_with_probability_p() {
    let d = synthetic();
    let cfg = TrainConfig { rollouts_per_epoch: Some(512), ..train_cfg([1, 1, 1]) };
    let mut t = Trainer::new(&d, tiny_config(15), cfg).unwrap();
    let share: Vec<f32> = (0..3).map(|_| t.run_epoch(|_, _, _, _| {}).unwrap().ground_truth_share).collect();
    assert_eq!(share[0], 1.0);
    assert_eq!(share[2], 0.0);
    // 56 flips (14 batches × 4 steps) with p falling from 1 to 0: mean 0.5, standard deviation of
    // the share ≈ 0.055 (the seed is fixed, so this never flakes).
    assert!((share[1] - 0.5).abs() < 0.15, "ramp share {}", share[1]);
}

/// The loss terms against a hand computation: squared error summed over features and KL to
/// N(0, I) summed over latent dimensions, both averaged over the batch.
#[test]
fn losses_match_a_hand_computation() {
    let t = |v: &[f32], w: usize| Tensor::from_slice(v, (v.len() / w, w), &Device::Cpu).unwrap();
    let target = t(&[1.0, 2.0, 0.0, -1.0], 2);
    let prediction = t(&[0.0, 2.0, 3.0, 1.0], 2);
    // μ = 0, log σ² = 0 is the prior itself: KL 0.
    let prior = MvaeOutput { prediction: prediction.clone(), mu: t(&[0.0; 6], 3), logvar: t(&[0.0; 6], 3) };
    let (r, k) = losses(&prior, &target).unwrap();
    assert!((r.to_scalar::<f32>().unwrap() - (1.0 + 0.0 + 9.0 + 4.0) / 2.0).abs() < 1e-6);
    assert!(k.to_scalar::<f32>().unwrap().abs() < 1e-7);
    // One latent off the prior: KL = ½ (μ² + σ² − 1 − log σ²) per dimension.
    let (mu, lv) = ([1.0, 0.0, 0.0, 0.0, -2.0, 0.0], [0.0, 1.0, 0.0, 0.0, 0.0, -1.0]);
    let want: f32 = mu.iter().zip(&lv).map(|(m, l): (&f32, &f32)| 0.5 * (m * m + l.exp() - 1.0 - l)).sum::<f32>() / 2.0;
    let off = MvaeOutput { prediction, mu: t(&mu, 3), logvar: t(&lv, 3) };
    let (_, k) = losses(&off, &target).unwrap();
    assert!((k.to_scalar::<f32>().unwrap() - want).abs() < 1e-5, "KL {} vs {want}", k.to_scalar::<f32>().unwrap());
}

#[test]
fn resume_after_a_kill_matches_an_uninterrupted_run() {
    let d = synthetic();
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("m.ckpt.safetensors");
    let mut straight = Trainer::new(&d, tiny_config(15), train_cfg([1, 2, 1])).unwrap();
    for _ in 0..4 {
        straight.run_epoch(|_, _, _, _| {}).unwrap();
    }
    {
        let mut first = Trainer::new(&d, tiny_config(15), train_cfg([1, 2, 1])).unwrap();
        for _ in 0..2 {
            first.run_epoch(|_, _, _, _| {}).unwrap();
        }
        first.save_checkpoint(&ckpt).unwrap();
        // Dropped here: the process "dies" with only the checkpoint on disk.
    }
    let mut resumed = Trainer::resume(&d, &ckpt).unwrap();
    assert_eq!(resumed.epoch, 2);
    while resumed.epoch < 4 {
        resumed.run_epoch(|_, _, _, _| {}).unwrap();
    }
    let (a, b) = (straight.parameters(), resumed.parameters());
    assert_eq!(a.len(), b.len());
    for ((na, _, va), (nb, _, vb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        assert_eq!(va, vb, "parameter {na} differs");
    }
    // A checkpoint whose settings ask for sizes no run has: an error naming it, not an abort.
    let f = TensorFile::from_bytes(&std::fs::read(&ckpt).unwrap()).unwrap();
    for (key, value) in [("batch_size", 1u64 << 40), ("rollout", 0)] {
        let mut w = TensorFileWriter::copy_of(&f);
        let mut train: serde_json::Value = serde_json::from_str(f.meta("train").unwrap()).unwrap();
        train[key] = value.into();
        w.meta("train", train.to_string());
        let bad = dir.path().join("bad.ckpt.safetensors");
        std::fs::write(&bad, w.to_bytes()).unwrap();
        let e = format!("{:#}", Trainer::resume(&d, &bad).err().expect("absurd settings"));
        assert!(e.contains("bad.ckpt.safetensors") && e.contains("within"), "{e}");
    }
}

#[test]
fn bad_weight_files_are_errors() {
    let d = synthetic();
    let t = Trainer::new(&d, tiny_config(15), train_cfg([1, 0, 0])).unwrap();
    let bytes = t.export_decoder(false);
    let model = MotionModel::from_bytes(&bytes).unwrap();
    assert_eq!(model.info.config, tiny_config(15));
    // The file says how it was trained.
    let summary = model.training_summary();
    assert!(summary.starts_with("trained 0 epochs (1/0/0) of 64 rollouts"), "{summary}");
    assert!(
        summary.contains(&format!("data 2 clips 240 frames, trainer {}", model.training.as_ref().unwrap()["commit"].as_str().unwrap())),
        "{summary}"
    );
    for cut in [0, 10, bytes.len() / 2, bytes.len() - 3] {
        assert!(MotionModel::from_bytes(&bytes[..cut]).is_err(), "truncated at {cut}");
    }
    // Same tensors, but the file claims a wider hidden layer.
    let f = TensorFile::from_bytes(&bytes).unwrap();
    let mut w = TensorFileWriter::copy_of(&f);
    w.meta_json("config", &MvaeConfig { hidden_size: 32, ..tiny_config(15) });
    let err = MotionModel::from_bytes(&w.to_bytes()).err().expect("mismatched shapes must fail").to_string();
    assert!(err.contains("decoder weights"), "{err}");
    // Sizes no decoder has (none, or more than memory holds) are refused before anything is built.
    for bad in [
        MvaeConfig { num_experts: 0, ..tiny_config(15) },
        MvaeConfig { hidden_size: 0, ..tiny_config(15) },
        MvaeConfig { latent_size: 1 << 40, ..tiny_config(15) },
    ] {
        w.meta_json("config", &bad);
        let err = MotionModel::from_bytes(&w.to_bytes()).err().expect("absurd sizes must fail").to_string();
        assert!(err.contains("config") && err.contains("not within"), "{err}");
    }
    // f16 export loads and stays close to f32.
    let half = MotionModel::from_bytes(&t.export_decoder(true)).unwrap();
    let prev = Tensor::randn(0f32, 1.0, (4, 15), &Device::Cpu).unwrap();
    let z = Tensor::randn(0f32, 1.0, (4, 4), &Device::Cpu).unwrap();
    let a = model.decode(&prev, &z).unwrap().0;
    let b = half.decode(&prev, &z).unwrap().0;
    let diff = (a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
    assert!(diff < 1e-2, "f16 changes outputs by {diff}");
}
