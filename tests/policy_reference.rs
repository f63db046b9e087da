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
