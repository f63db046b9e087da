//! Bad input at the command line (issue 34): absurd flag values, outputs that would overwrite
//! inputs, special files and symlink loops. Each case must exit with an error (not a panic, an
//! abort or a hang) that names the flag or the file, and leave its inputs as they were.

mod common;

use common::circle_walk;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Run the trainer with `args`; its exit code and what it printed. A run past 30 s is killed and
/// fails the test (a hang).
fn trainer(args: &[&str]) -> (i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(30) {
            child.kill().unwrap();
            panic!("trainer {args:?} hung");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr))
}

/// The run failed cleanly (exit 1 or clap's 2: not a panic's 101, an abort or a signal) and said `needle`.
fn refused(args: &[&str], needle: &str) {
    let (code, text) = trainer(args);
    assert!(code == 1 || code == 2, "{args:?} exited {code}: {text}");
    assert!(text.contains(needle), "{args:?} did not name {needle:?}: {text}");
}

/// A small import with two foot joints, written and imported here.
fn dataset(dir: &Path) -> PathBuf {
    std::fs::write(dir.join("walk.bvh"), circle_walk(40, 100.0)).unwrap();
    let out = dir.join("walk.safetensors");
    let (code, text) = trainer(&["import", "--data", dir.join("walk.bvh").to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}");
    out
}

#[test]
fn numeric_flags_out_of_range_are_refused_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let d = data.to_str().unwrap();
    let out = dir.path().join("o.safetensors");
    let o = out.to_str().unwrap();
    let mvae = ["train-mvae", "--dataset", d, "--out", o];
    for (flag, value) in [
        ("--lr", "NaN"),
        ("--lr", "-1"),
        ("--lr", "inf"),
        ("--beta", "-1"),
        ("--batch-size", "0"),
        ("--batch-size", "1000000000000"),
        ("--rollout", "0"),
        ("--epochs", "1,x,1"),
    ] {
        refused(&[&mvae[..], &[&format!("{flag}={value}")]].concat(), flag);
    }
    refused(&[&mvae[..], &["--epochs", "0,0,0"]].concat(), "--epochs");
    refused(&[&mvae[..], &["--rollouts-per-epoch", "10", "--batch-size", "64"]].concat(), "--rollouts-per-epoch");
    let policy = ["train-policy", "--task", "target", "--dataset", d, "--out", o];
    for (flag, value) in [
        ("--frames", "0"),
        ("--minutes", "-1"),
        ("--minutes", "NaN"),
        ("--gamma", "-1"),
        ("--gamma", "2"),
        ("--energy-weight", "NaN"),
        ("--wall-penalty", "NaN"),
        ("--speed-weight", "-0.5"),
        ("--envs", "1000000000"),
        ("--hidden", "0"),
        ("--hidden", "256,1000000000000"),
        ("--path-rates", "0,1"),
        ("--epochs", "0"),
    ] {
        refused(&[&policy[..], &[&format!("{flag}={value}")]].concat(), flag);
    }
    refused(&[&policy[..], &["--lr", "1e-5", "--lr-min", "1e-4"]].concat(), "--lr-min");
    for (flag, value) in [("--walks", "0"), ("--frames", "0"), ("--walks", "1000000000000")] {
        refused(&["eval-mvae", "--model", d, "--dataset", d, flag, value], flag);
    }
    refused(&["eval-mvae", "--model", d, "--dataset", d, "--walks", "100000", "--frames", "100000"], "--walks");
    for (flag, value) in [("--episodes", "0"), ("--mpc-episodes", "0")] {
        refused(&["eval-policy", "--task", "target", "--policy", d, "--dataset", d, flag, value], flag);
    }
    refused(&["export-clips", "--dataset", d, "--out", o, "--per-content", "0"], "--per-content");
    let bvh = dir.path().join("walk.bvh");
    let b = bvh.to_str().unwrap();
    for (flag, value) in [("--scale", "0"), ("--scale", "-1"), ("--scale", "NaN"), ("--scale", "inf"), ("--transition-window", "0")] {
        refused(&["import", "--data", b, "--out", o, &format!("{flag}={value}")], flag);
    }
    refused(&["import", "--data", b, "--out", o, "--forward-axis", "+x", "--up-axis=-x"], "--forward-axis");
    assert!(!out.exists(), "a refused run wrote its output");
}

#[test]
fn an_output_over_an_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let d = data.to_str().unwrap();
    let before = std::fs::read(&data).unwrap();
    let o = dir.path().join("o.safetensors");
    let o = o.to_str().unwrap();
    let bvh = dir.path().join("walk.bvh");
    refused(&["import", "--data", bvh.to_str().unwrap(), "--out", bvh.to_str().unwrap()], "--out");
    refused(&["train-mvae", "--dataset", d, "--out", d], "--dataset");
    refused(&["train-mvae", "--dataset", d, "--out", o, "--export", o], "--export");
    refused(&["export-clips", "--dataset", d, "--out", d], "--dataset");
    refused(&["export-model", "--checkpoint", d, "--out", d], "--checkpoint");
    refused(&["eval-mvae", "--model", d, "--dataset", d, "--speed-plot", d], "--speed-plot");
    refused(&["train-policy", "--task", "target", "--dataset", d, "--mvae", o, "--out", o], "--mvae");
    refused(&["train-policy", "--task", "maze", "--dataset", d, "--low-level", o, "--out", o], "--low-level");
    assert_eq!(std::fs::read(&data).unwrap(), before);
    assert!(std::fs::read(&bvh).unwrap().starts_with(b"HIERARCHY"));
}

#[test]
fn an_import_its_reader_would_refuse_is_not_written() {
    let dir = tempfile::tempdir().unwrap();
    let walk = circle_walk(40, 100.0);
    let out = dir.path().join("o.safetensors");
    let time = walk.lines().find(|l| l.starts_with("Frame Time:")).unwrap().to_string();
    // A frame time that makes no frame rate, and a root that jumps 1e9 BVH units (1e7 m) in a frame.
    let fast = walk.replace(&time, "Frame Time: 1e-40");
    let motion = walk.find("Frame Time:").unwrap();
    let (head, frames) = walk.split_at(motion);
    let mut lines: Vec<String> = frames.lines().map(String::from).collect();
    let first: Vec<&str> = lines[10].split_whitespace().collect();
    lines[10] = std::iter::once("1e9").chain(first[1..].iter().copied()).collect::<Vec<_>>().join(" ");
    let teleport = format!("{head}{}\n", lines.join("\n"));
    for (name, text, needle) in [("fast.bvh", fast, "fps"), ("teleport.bvh", teleport, "clip `teleport` frame")] {
        let bvh = dir.path().join(name);
        std::fs::write(&bvh, text).unwrap();
        refused(&["import", "--data", bvh.to_str().unwrap(), "--out", out.to_str().unwrap()], needle);
        assert!(!out.exists(), "{name}: written");
    }
}

#[test]
fn special_files_and_symlink_loops_neither_hang_nor_repeat() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir_all(data.join("sub")).unwrap();
    std::fs::write(data.join("sub/walk.bvh"), circle_walk(40, 100.0)).unwrap();
    // A link back up the tree, and a second link to the same file.
    std::os::unix::fs::symlink(&data, data.join("sub/loop")).unwrap();
    std::os::unix::fs::symlink(data.join("sub/walk.bvh"), data.join("again.bvh")).unwrap();
    let out = dir.path().join("o.safetensors");
    let (code, text) = trainer(&["import", "--data", data.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("clips 1 "), "one file, imported once: {text}");
    // A FIFO named like a BVH file: refused, not read (a read would block for ever).
    let fifo = dir.path().join("pipe.bvh");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    refused(&["import", "--data", fifo.to_str().unwrap(), "--out", out.to_str().unwrap()], "pipe.bvh");
    std::fs::rename(&fifo, data.join("pipe.bvh")).unwrap();
    let (code, text) = trainer(&["import", "--data", data.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "a FIFO inside a folder is passed over: {text}");
}
