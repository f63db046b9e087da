//! `write_atomic` under `kill -9`: a child process rewrites a file in a loop and is killed at
//! random moments, 20 times; the file is always one whole version, never a torn one.

use std::path::Path;
use std::process::Command;
use std::time::Duration;
use trainer::io::write_atomic;

const CHILD: &str = "ATOMIC_WRITE_CHILD";
/// Large enough that a write takes a while, so kills land inside writes too.
const SIZE: usize = 8 << 20;

/// Version `k`: its number in the first 8 bytes, then `SIZE` bytes of `k % 251`.
fn version(k: u64) -> Vec<u8> {
    let mut v = k.to_le_bytes().to_vec();
    v.resize(8 + SIZE, (k % 251) as u8);
    v
}

fn whole(bytes: &[u8]) -> Result<u64, String> {
    if bytes.len() != 8 + SIZE {
        return Err(format!("{} bytes", bytes.len()));
    }
    let k = u64::from_le_bytes(bytes[..8].try_into().unwrap());
    match bytes[8..].iter().position(|&b| b != (k % 251) as u8) {
        None => Ok(k),
        Some(at) => Err(format!("version {k} torn at byte {at}")),
    }
}

/// In the child: rewrite the file forever (the parent kills it).
#[test]
fn child_rewrites_until_killed() {
    let Ok(path) = std::env::var(CHILD) else { return };
    for k in 1.. {
        write_atomic(Path::new(&path), &version(k)).unwrap();
    }
}

#[test]
fn a_kill_leaves_a_whole_version() {
    if std::env::var(CHILD).is_ok() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("atomic-write-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ckpt.safetensors");
    write_atomic(&path, &version(0)).unwrap();
    let mut seen = Vec::new();
    for attempt in 0..20u64 {
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "child_rewrites_until_killed", "--test-threads", "1"])
            .env(CHILD, &path)
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // 50–430 ms: past start-up, at varying points of a write.
        std::thread::sleep(Duration::from_millis(50 + (attempt * 7919) % 380));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        seen.push(whole(&bytes).unwrap_or_else(|e| panic!("kill {attempt}: {e}")));
    }
    std::fs::remove_dir_all(&dir).ok();
    // The kills landed after some writes had completed (else the test proves nothing).
    assert!(seen.iter().any(|&k| k > 0), "no write completed before a kill: {seen:?}");
    eprintln!("versions left by 20 kills: {seen:?}");
}
