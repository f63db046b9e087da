//! BVH import on fixtures written here: FK, features, mirroring, root integration, malformed input.

use glam::{Vec2, Vec3};
use mvae::bvh::Bvh;
use mvae::character::Root;
use mvae::pose::{features, root_of, PoseLayout, RootAxes};
use std::path::PathBuf;
use trainer::import::{import, ImportOptions, Mirror};

mod common;
use common::circle_walk;

fn axes() -> RootAxes {
    RootAxes { root_joint: 1, forward: Vec3::Z, up: Vec3::X }
}

#[test]
fn forward_kinematics_applies_channels_in_written_order() {
    let text = "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT B\n {\n  OFFSET 0 0 10\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 0 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n100 200 300 90 90 0 0 0 0\n";
    let b = Bvh::parse(text, "t.bvh").unwrap();
    let f = &b.forward_kinematics(0.01)[0];
    // Rz(90)·Rx(90) maps the offset (0, 0, 10) to (10, 0, 0); the reverse order would give (0, -10, 0).
    assert!((f.positions[0] - Vec3::new(1.0, 2.0, 3.0)).length() < 1e-6);
    assert!((f.positions[1] - Vec3::new(1.1, 2.0, 3.0)).length() < 1e-6, "{:?}", f.positions[1]);
}

#[test]
fn circle_features_match_the_geometry() {
    let b = Bvh::parse(&circle_walk(60, 200.0), "circle.bvh").unwrap();
    let frames = b.forward_kinematics(0.01);
    let feats = features(&frames, &axes());
    assert_eq!(feats.len(), 59);
    let layout = PoseLayout::new(b.joints.len());
    assert_eq!(feats[0].len(), layout.dim());
    for p in &feats {
        // Chord of the circle seen from the previous frame's facing: forward 2R sin(dθ/2) cos(dθ/2), left 2R sin²(dθ/2).
        let chord = 2.0 * 2.0 * (0.015f32).sin();
        assert!((p[1] - chord * 0.015f32.cos()).abs() < 1e-5, "forward {}", p[1]);
        assert!((p[0] - chord * 0.015f32.sin()).abs() < 1e-5, "left {}", p[0]);
        assert!((p[2] - 0.03).abs() < 1e-5, "turn {}", p[2]);
        // The Hips are above the root, 0.9 m up, give or take the bob.
        let hips = layout.position(p, 1);
        assert!(hips.x.abs() < 1e-5 && hips.z.abs() < 1e-5 && (hips.y - 0.9).abs() < 0.021);
    }
}

#[test]
fn integrating_root_velocities_reproduces_world_positions() {
    let b = Bvh::parse(&circle_walk(120, 150.0), "circle.bvh").unwrap();
    let frames = b.forward_kinematics(0.01);
    let feats = features(&frames, &axes());
    let layout = PoseLayout::new(b.joints.len());
    let (p0, h0) = root_of(&frames[0], &axes());
    let mut root = Root::new(Vec2::new(p0.x, p0.z), h0);
    let mut worst = 0f32;
    for (t, p) in feats.iter().enumerate() {
        root.integrate(p);
        for (a, b) in root.world_joints(&layout, p).iter().zip(&frames[t + 1].positions) {
            worst = worst.max((*a - *b).length());
        }
    }
    assert!(worst <= 1e-4, "max error {worst} m");
}

#[test]
fn mirroring_twice_is_identity_and_mirrors_the_turn() {
    let bvh = Bvh::parse(&circle_walk(40, 200.0), "circle.bvh").unwrap();
    let frames = bvh.forward_kinematics(0.01);
    let names: Vec<String> = bvh.joints.iter().map(|j| j.name.clone()).collect();
    let parents: Vec<i32> = bvh.joints.iter().map(|j| j.parent.map_or(-1, |p| p as i32)).collect();
    let m = Mirror::new(&names, &parents, &frames);
    let once: Vec<_> = frames.iter().map(|f| m.apply(f)).collect();
    let twice: Vec<_> = once.iter().map(|f| m.apply(f)).collect();
    let (f0, f1, f2) = (features(&frames, &axes()), features(&once, &axes()), features(&twice, &axes()));
    for (a, b) in f0.iter().flatten().zip(f2.iter().flatten()) {
        assert!((a - b).abs() < 1e-5);
    }
    let layout = PoseLayout::new(names.len());
    for (a, b) in f0.iter().zip(&f1) {
        assert!((a[2] + b[2]).abs() < 1e-5, "turn is negated");
        assert!((a[0] + b[0]).abs() < 1e-5 && (a[1] - b[1]).abs() < 1e-5, "lateral velocity negated");
        // Left leg of the mirror = right leg of the original, reflected in x.
        let (l, r) = (layout.position(b, 4), layout.position(a, 6));
        assert!((l - Vec3::new(-r.x, r.y, r.z)).length() < 1e-5);
        // The mirrored world frames are proper rotations with bones where FK puts them.
        // (The Hips, joint 1, take their translation from channels, not the offset.)
        for (j, &p) in parents.iter().enumerate().filter(|(j, p)| **p >= 0 && *j != 1) {
            let o = once[0].rotations[j];
            assert!((o.determinant() - 1.0).abs() < 1e-4);
            let p = p as usize;
            let bone = once[0].rotations[p].transpose() * (once[0].positions[j] - once[0].positions[p]);
            assert!((bone.length() - (Vec3::from(bvh.joints[j].offset).length() * 0.01)).abs() < 1e-4);
        }
    }
}

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn import_skips_static_dummy_root_and_adds_mirrors() {
    let dir = tempfile::tempdir().unwrap();
    let files = vec![write(&dir, "a.bvh", &circle_walk(30, 200.0)), write(&dir, "b.bvh", &circle_walk(20, 100.0))];
    let opts = ImportOptions { mirror: true, ..ImportOptions::default() };
    let d = import(&files, &opts, false).unwrap().dataset;
    assert_eq!(d.skeleton.names[0], "Hips", "joint_Root never moves and is dropped");
    assert_eq!(d.skeleton.parents[0], -1);
    assert_eq!(d.layout.joints, 7);
    assert_eq!(d.clips.len(), 4);
    assert_eq!(d.num_frames(), 2 * (29 + 19));
    assert!((d.skeleton.bone_lengths[2] - (0.3f32.hypot(0.02))).abs() < 1e-5, "Head bone");
    assert!(d.clips[1].mirrored && d.clips[1].name == "a_mirror");
}

fn expect_error(text: &str, line: usize, needle: &str) {
    let e = Bvh::parse(text, "bad.bvh").unwrap_err();
    assert_eq!(e.line, line, "{e}");
    assert!(e.to_string().starts_with(&format!("bad.bvh:{line}:")), "{e}");
    assert!(e.msg.contains(needle), "{e}");
}

#[test]
fn malformed_input_names_the_line() {
    let good = circle_walk(3, 100.0);
    let lines: Vec<&str> = good.lines().collect();
    let motion = lines.iter().position(|l| *l == "MOTION").unwrap() + 1; // 1-based line of MOTION
                                                                         // Truncated MOTION block: the last frame line is gone.
    expect_error(&lines[..lines.len() - 1].join("\n"), lines.len() - 1, "truncated");
    // A frame line with one value missing.
    let mut short = lines.clone();
    let cut = short[motion + 3].rsplit_once(' ').unwrap().0.to_string();
    short[motion + 3] = &cut;
    expect_error(&short.join("\n"), motion + 4, "values");
    // Non-numeric value.
    let bad = lines[motion + 2].replacen("0.000000", "abc", 1);
    let mut nonnum = lines.clone();
    nonnum[motion + 2] = &bad;
    expect_error(&nonnum.join("\n"), motion + 3, "non-numeric");
    // Unknown channel name on line 5.
    expect_error(&good.replacen("Xposition", "Wposition", 1), 5, "unknown channel");
    // Zero frames.
    expect_error(&good.replace("Frames: 3", "Frames: 0"), motion + 1, "zero frames");
}

#[test]
fn non_finite_numbers_huge_counts_and_broken_structure_are_errors() {
    let good = circle_walk(3, 100.0);
    let lines: Vec<&str> = good.lines().collect();
    let motion = lines.iter().position(|l| *l == "MOTION").unwrap() + 1;
    // `nan` and `inf` parse as f32 but are no motion.
    for bad in ["nan", "inf", "-inf", "NaN"] {
        let frame = lines[motion + 2].replacen("0.000000", bad, 1);
        let mut text = lines.clone();
        text[motion + 2] = &frame;
        expect_error(&text.join("\n"), motion + 3, "non-finite");
    }
    expect_error(&good.replacen("OFFSET 0 12 0", "OFFSET 0 inf 0", 1), 12, "finite number");
    expect_error(&good.replace("Frame Time: 0.0333333", "Frame Time: inf"), motion + 2, "Frame Time");
    expect_error(&good.replace("Frame Time: 0.0333333", "Frame Time: -1"), motion + 2, "Frame Time");
    // A count far beyond the file's lines is an error, not an allocation of that size.
    expect_error(&good.replace("Frames: 3", "Frames: 999999999999"), motion + 1, "only");
    // Missing sections and a second root.
    expect_error(&good.replacen("HIERARCHY", "", 1), 2, "`HIERARCHY`");
    let no_motion: Vec<&str> = lines[..motion - 1].to_vec();
    expect_error(&no_motion.join("\n"), no_motion.len(), "no MOTION");
    let hierarchy_end = motion - 1;
    let mut two_roots = lines[..hierarchy_end].to_vec();
    two_roots.extend_from_slice(&lines[1..hierarchy_end]);
    two_roots.extend_from_slice(&lines[hierarchy_end..]);
    expect_error(&two_roots.join("\n"), hierarchy_end + 1, "second ROOT");
    // Nesting deeper than any skeleton: an error on the joint that goes too deep, no deep recursion.
    let deep = format!("HIERARCHY\nROOT r\n{{\nOFFSET 0 0 0\n{}", "JOINT j\n{\nOFFSET 0 1 0\n".repeat(100_000));
    let e = Bvh::parse(&deep, "deep.bvh").unwrap_err();
    assert!(e.msg.contains("nested"), "{e}");
}

#[test]
fn mismatched_hierarchy_is_an_error_unless_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(&dir, "a.bvh", &circle_walk(10, 100.0));
    let other = circle_walk(10, 100.0).replace("JOINT Head", "JOINT Neck");
    let bad = write(&dir, "b.bvh", &other);
    let e = import(&[good.clone(), bad.clone()], &ImportOptions::default(), false).err().unwrap().to_string();
    let head_line = other.lines().position(|l| l.contains("JOINT Neck")).unwrap() + 1;
    assert!(e.contains(&format!("b.bvh:{head_line}:")), "{e}");
    let opts = ImportOptions { skip_bad: true, ..ImportOptions::default() };
    let r = import(&[good, bad], &opts, false).unwrap();
    assert_eq!(r.dataset.clips.len(), 1);
    assert_eq!(r.skipped.len(), 1);
}

#[test]
fn a_model_and_a_dataset_of_different_skeletons_are_an_error_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    let data = import(&[write(&dir, "a.bvh", &circle_walk(30, 200.0))], &ImportOptions::default(), false).unwrap().dataset;
    let cfg = mvae::model::MvaeConfig {
        latent_size: 4,
        hidden_size: 8,
        num_experts: 2,
        gate_hidden_size: 8,
        ..mvae::model::MvaeConfig::paper(data.layout.dim())
    };
    let t =
        trainer::train::Trainer::new(&data, cfg, trainer::train::TrainConfig { batch_size: 4, shards: 1, ..Default::default() }).unwrap();
    let model = dir.path().join("m.safetensors");
    std::fs::write(&model, t.export_decoder(false)).unwrap();
    let same = dir.path().join("same.safetensors");
    std::fs::write(&same, data.to_bytes()).unwrap();
    assert!(trainer::io::load_model_and_data(&model, &same).is_ok());
    let one_joint = mvae::dataset::Dataset::new(
        PoseLayout::new(1),
        mvae::skeleton::Skeleton { names: vec!["Hips".into()], parents: vec![-1], bone_lengths: vec![0.0], rig: None },
        vec![(data.clips[0].clone(), vec![vec![0.0; PoseLayout::new(1).dim()]; 3])],
        30.0,
    );
    let other = dir.path().join("other.safetensors");
    std::fs::write(&other, one_joint.to_bytes()).unwrap();
    let e = trainer::io::load_model_and_data(&model, &other).err().expect("different layouts").to_string();
    assert!(e.contains("other.safetensors") && e.contains("m.safetensors") && e.contains("different pose layouts"), "{e}");
}

#[test]
fn transitions_join_walks_to_runs_and_name_their_sources() {
    use trainer::import::{summary, TRANSITION_CONTENT};
    use trainer::transition::TransitionOptions;
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("cfg")).unwrap();
    write(&dir, "cfg/content_label.txt", "dataset-2_walk\ndataset-2_run\n");
    // The fixture's lower legs renamed to feet: transitions need two foot joints for the stance foot.
    let with_feet = |frames, radius| circle_walk(frames, radius).replace("LowerLeg", "Foot");
    // 3 cm and 7.5 cm per frame around the circle: 0.9 and 2.25 m/s.
    let files = vec![write(&dir, "walk.bvh", &with_feet(60, 100.0)), write(&dir, "run.bvh", &with_feet(60, 250.0))];
    write(&dir, "walk.json", r#"{"content": 0}"#);
    write(&dir, "run.json", r#"{"content": 1}"#);
    let t = TransitionOptions { pairs_per_kind: 3, ..Default::default() };
    let opts = ImportOptions { mirror: true, transitions: Some(t), ..ImportOptions::default() };
    let d = import(&files, &opts, false).unwrap().dataset;
    let captured: Vec<&str> = d.clips.iter().filter(|c| !c.is_synthetic()).map(|c| c.name.as_str()).collect();
    assert_eq!(captured, ["walk", "walk_mirror", "run", "run_mirror"]);
    let synthetic: Vec<_> = d.clips.iter().filter(|c| c.is_synthetic()).collect();
    assert!(!synthetic.is_empty());
    for c in &synthetic {
        assert_eq!(c.content.as_deref(), Some(TRANSITION_CONTENT));
        assert_eq!(c.sources.len(), 2);
        assert!(c.sources.iter().all(|s| captured.contains(&s.as_str())), "{:?}", c.sources);
        // margin + matched frame + window + margin world frames: one feature row fewer.
        assert_eq!(c.len(), t.margin + t.window + t.margin);
    }
    // A walk to a run starts at the walk's speed and ends at the run's, in m per frame.
    let speed = |i: usize| Vec2::new(d.frame(i)[0], d.frame(i)[1]).length();
    let walk_to_run = synthetic.iter().find(|c| c.name.contains("walk-to-run")).expect("a walk-to-run transition");
    assert!(walk_to_run.sources[0].starts_with("walk") && walk_to_run.sources[1].starts_with("run"));
    assert!((speed(walk_to_run.start) - 0.03).abs() < 2e-3, "{}", speed(walk_to_run.start));
    assert!((speed(walk_to_run.end - 1) - 0.075).abs() < 4e-3, "{}", speed(walk_to_run.end - 1));
    let s = summary(&d);
    assert!(s.contains(&format!("synthesised transitions: {} clips", synthetic.len())), "{s}");
    assert!(s.contains("walk-to-run") && s.contains("foot skate"), "{s}");

    // With run turns: each run clip (the mirror too) bent once, its one source named, turning the
    // way its name says in the middle and straight at its ends.
    let bent = ImportOptions { transitions: Some(TransitionOptions { run_turn_share: 1.0, ..t }), ..opts.clone() };
    let d = import(&files, &bent, false).unwrap().dataset;
    let turns: Vec<_> = d.clips.iter().filter(|c| c.name.contains("run-turn-")).collect();
    assert_eq!(turns.len(), 2, "{:?}", turns.iter().map(|c| &c.name).collect::<Vec<_>>());
    for c in &turns {
        assert_eq!(c.content.as_deref(), Some(TRANSITION_CONTENT));
        assert!(c.sources.len() == 1 && c.sources[0].starts_with("run"), "{:?}", c.sources);
        let source = d.clips.iter().find(|s| s.name == c.sources[0]).unwrap();
        assert_eq!(c.len(), source.len());
        let left = if c.name.contains("run-turn-left") { 1.0 } else { -1.0 };
        let extra = |k: usize| d.frame(c.start + k)[2] - d.frame(source.start + k)[2];
        assert!(left * extra(c.len() / 2) > 29f32.to_radians() / 30.0, "{}: {}", c.name, extra(c.len() / 2));
        assert!(extra(2).abs() < 1e-5 && extra(c.len() - 2).abs() < 1e-5);
    }
    assert!(summary(&d).contains("run-turn-"));

    // The plain fixture has no foot joints: the error says what the flag needs.
    let plain = vec![write(&dir, "walk.bvh", &circle_walk(60, 100.0)), write(&dir, "run.bvh", &circle_walk(60, 250.0))];
    let e = import(&plain, &opts, false).err().expect("no feet").to_string();
    assert!(e.contains("--transitions needs two foot joints"), "{e}");
}

/// `--motion-types`: each frame typed by its clip's content through the map, a mirrored left-hand
/// action typed as the right-hand one, unlisted contents and transitions as locomotion, `-`
/// contents left out; the types survive the file and the summary counts them.
#[test]
fn motion_types_follow_the_content_and_its_mirror() {
    use trainer::import::{summary, TypeMap};
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("cfg")).unwrap();
    write(&dir, "cfg/content_label.txt", "dataset-2_walk\ndataset-2_raise-up-left-hand\ndataset-2_call\n");
    let files = vec![
        write(&dir, "walk.bvh", &circle_walk(20, 100.0)),
        write(&dir, "raise.bvh", &circle_walk(10, 100.0)),
        write(&dir, "call.bvh", &circle_walk(10, 100.0)),
    ];
    for (name, content) in [("walk", 0), ("raise", 1), ("call", 2)] {
        write(&dir, &format!("{name}.json"), &format!(r#"{{"content": {content}}}"#));
    }
    let map = TypeMap::parse("# actions\nraise-up-left-hand raise-left\nraise-up-right-hand raise-right  # the mirror\ncall -\n").unwrap();
    assert_eq!(map.names, ["locomotion", "raise-left", "raise-right"]);
    let opts = ImportOptions { mirror: true, motion_types: Some(map), ..ImportOptions::default() };
    let d = import(&files, &opts, false).unwrap().dataset;
    let names: Vec<&str> = d.clips.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["walk", "walk_mirror", "raise", "raise_mirror"], "call is left out");
    let types: Vec<usize> = d.clips.iter().map(|c| d.motion_type(c.start)).collect();
    assert_eq!(types, [0, 0, 1, 2]);
    assert_eq!(d.motion_types.frames_by_type(), [38, 9, 9]);
    let back = mvae::dataset::Dataset::from_bytes(&d.to_bytes()).unwrap();
    assert_eq!(back.motion_types, d.motion_types);
    let s = summary(&d);
    assert!(s.contains("frames by motion type") && s.contains("raise-right"), "{s}");
    for (bad, want) in [("kick", "not `CONTENT TYPE`"), ("kick a\nkick b", "listed twice")] {
        assert!(TypeMap::parse(bad).unwrap_err().contains(want), "{bad}");
    }
}

/// An action is over where its clip stands still to the end: those frames are typed locomotion, so
/// the data has the change back to locomotion (a start leaves from such frames). A clip that never
/// moves keeps its type throughout.
#[test]
fn an_actions_still_end_is_typed_locomotion() {
    use trainer::import::TypeMap;
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("cfg")).unwrap();
    write(&dir, "cfg/content_label.txt", "dataset-2_walk\ndataset-2_raise-up-left-hand\n");
    // 20 moving frames, then the last of them held for 10 more.
    let moving = circle_walk(20, 100.0);
    let last = moving.lines().last().unwrap().to_string();
    let held = format!("{}{}", moving.replace("Frames: 20", "Frames: 30"), format!("{last}\n").repeat(10));
    let files = vec![write(&dir, "walk.bvh", &circle_walk(20, 100.0)), write(&dir, "raise.bvh", &held)];
    for (name, content) in [("walk", 0), ("raise", 1)] {
        write(&dir, &format!("{name}.json"), &format!(r#"{{"content": {content}}}"#));
    }
    let types = TypeMap::parse("raise-up-left-hand raise-left\nraise-up-right-hand raise-right\n").unwrap();
    let opts = ImportOptions { mirror: true, motion_types: Some(types), ..ImportOptions::default() };
    let d = import(&files, &opts, false).unwrap().dataset;
    for (name, t) in [("raise", 1), ("raise_mirror", 2)] {
        let c = d.clips.iter().find(|c| c.name == name).unwrap();
        let of: Vec<usize> = (c.start..c.end).map(|i| d.motion_type(i)).collect();
        assert_eq!(of, [vec![t; 19], vec![0; 10]].concat(), "{name}");
    }
    let walk = d.clips.iter().find(|c| c.name == "walk").unwrap();
    assert!((walk.start..walk.end).all(|i| d.motion_type(i) == 0));
}

/// With `--transitions`, walks and runs stop into an action's first rest frames and walks start
/// from its last (`transition::Kind::REST`); a stop is typed as the action it leads into (a
/// mirrored action's as the other side's), a start as locomotion.
#[test]
fn stops_into_an_action_are_typed_as_the_action() {
    use trainer::import::TypeMap;
    use trainer::transition::TransitionOptions;
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("cfg")).unwrap();
    write(&dir, "cfg/content_label.txt", "dataset-2_walk\ndataset-2_raise-up-left-hand\ndataset-2_run\n");
    let with_feet = |text: String| text.replace("LowerLeg", "Foot");
    // Standing still: the walk's first frame, held.
    let first = circle_walk(1, 100.0);
    let (head, line) = first.rsplit_once("Frame Time: 0.0333333\n").unwrap();
    let still = format!("{}Frame Time: 0.0333333\n{}", head.replace("Frames: 1", "Frames: 60"), line.repeat(60));
    let files = vec![
        write(&dir, "walk.bvh", &with_feet(circle_walk(80, 100.0))),
        write(&dir, "walk2.bvh", &with_feet(circle_walk(80, 150.0))),
        write(&dir, "raise.bvh", &with_feet(still)),
        write(&dir, "run.bvh", &with_feet(circle_walk(80, 300.0))),
    ];
    for (name, content) in [("walk", 0), ("walk2", 0), ("raise", 1), ("run", 2)] {
        write(&dir, &format!("{name}.json"), &format!(r#"{{"content": {content}}}"#));
    }
    let types = TypeMap::parse("raise-up-left-hand raise-left\nraise-up-right-hand raise-right\n").unwrap();
    let t = TransitionOptions { pairs_per_kind: 3, ..Default::default() };
    let opts = ImportOptions { mirror: true, transitions: Some(t), motion_types: Some(types), ..ImportOptions::default() };
    let d = import(&files, &opts, false).unwrap().dataset;
    let of = |kind: &str| d.clips.iter().filter(|c| c.name.starts_with(&format!("transition_{kind}_"))).collect::<Vec<_>>();
    let (walk_stops, run_stops, starts) = (of("walk-to-rest"), of("run-to-rest"), of("rest-to-walk"));
    assert!(!walk_stops.is_empty() && !run_stops.is_empty() && !starts.is_empty());
    assert!(run_stops.iter().all(|c| c.sources[0].starts_with("run")), "{:?}", run_stops.iter().map(|c| &c.sources).collect::<Vec<_>>());
    for c in walk_stops.into_iter().chain(run_stops) {
        let want = if c.sources[1] == "raise" { 1 } else { 2 };
        assert!((c.start..c.end).all(|i| d.motion_type(i) == want), "{} {:?}", c.name, c.sources);
    }
    assert!(starts.iter().all(|c| (c.start..c.end).all(|i| d.motion_type(i) == 0)));
}
