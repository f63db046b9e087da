//! Native policy outputs for fixed weights and observations, written to a fixture the wasm test
//! compares against. Run with `UPDATE_FIXTURES=1 … -- --nocapture` after changing the policy code.
#![cfg(not(target_arch = "wasm32"))]

mod common;

use common::*;
use mvae::controller::policy::Policy;
use mvae::tensor_file::TensorFile;

const REFERENCE_PATH: &str = "tests/fixtures/policy_reference.safetensors";

#[test]
fn fixture_matches_the_native_policy() {
    let (bytes, obs) = reference_policy();
    let p = Policy::from_bytes(&bytes).unwrap();
    let (actions, values) = (p.act(&obs, POLICY_BATCH).unwrap(), p.value(&obs, POLICY_BATCH).unwrap());
    if std::env::var_os("UPDATE_FIXTURES").is_some() {
        std::fs::write(REFERENCE_PATH, reference_file(&actions, &values)).unwrap();
        eprintln!("UPDATE_FIXTURES: regenerated {REFERENCE_PATH}, not compared");
        return;
    }
    let f = TensorFile::from_bytes(&std::fs::read(REFERENCE_PATH).unwrap()).unwrap();
    let worst = max_abs_diff(&actions, &f.f32("actions").unwrap().data).max(max_abs_diff(&values, &f.f32("values").unwrap().data));
    assert!(worst < 1e-5, "the fixture is stale (max diff {worst}); rerun with UPDATE_FIXTURES=1");
}

/// The value map's shortcut (the pose's part of the first layer computed once, on the kernel)
/// gives the critic's values, for the shipped Target policy and the small reference one.
#[test]
fn value_map_equals_the_critic() {
    use mvae::controller::policy::ValueMap;
    let shipped = std::fs::read("assets/target.safetensors").unwrap();
    for bytes in [reference_policy().0, shipped] {
        let p = Policy::from_bytes(&bytes).unwrap();
        let (o, pose_len) = (p.info.config.observation, p.info.pose);
        let k = o - pose_len;
        let pose: Vec<f32> = (0..pose_len).map(|i| (i as f32 * 0.11).sin() * 0.5).collect();
        let rows = 7; // not a multiple of the kernel's 4-row blocks
        let features: Vec<f32> = (0..rows * k).map(|i| (i as f32 * 1.3).cos() * 4.0).collect();
        let obs: Vec<f32> = features.chunks_exact(k).flat_map(|f| pose.iter().chain(f).copied()).collect();
        let want = p.value(&obs, rows).unwrap();
        let got = ValueMap::new(&p).unwrap().values(&pose, &features);
        let scale = want.iter().fold(1.0f32, |m, v| m.max(v.abs()));
        assert!(max_abs_diff(&got, &want) < 1e-4 * scale, "{got:?} vs {want:?}");
    }
}
