//! The browser layer's logic under node: the MPC cell's worker protocol (state packing, rollout
//! shares, sync) and the cells' limits. Drawing needs a canvas and is left to the browser test.
#![cfg(target_arch = "wasm32")]

mod common;

use common::*;
use js_sys::{Array, Float32Array};
use mvae::web::{mpc_rollouts, Clips, Model, MpcTargetCell, RandomWalkCell};
use wasm_bindgen_test::*;

fn load() -> (Model, Clips) {
    (Model::new(MODEL).unwrap(), Clips::new(CLIPS).unwrap())
}

fn shares(parts: &[Vec<f32>]) -> Array {
    parts.iter().map(|p| Float32Array::from(p.as_slice())).collect()
}

/// What a leader worker does: plan on a share of the samples from the page's state and apply it;
/// the page's cell then takes the same state with `sync` and shows the same character.
#[wasm_bindgen_test]
fn a_synced_cell_shows_what_the_planning_cell_computed() {
    let (model, clips) = load();
    let (mut leader, mut page) = (MpcTargetCell::new(&model, &clips, 1).unwrap(), MpcTargetCell::new(&model, &clips, 2).unwrap());
    // A target of the leader's own (the ground under a pixel low in the default view), so that
    // sync has to carry it.
    let first = leader.target();
    assert!(leader.click(0.5, 0.95), "the pixel shows no ground");
    assert_ne!(leader.target(), first);
    for step in 0..5 {
        let request = leader.plan_request();
        let parts = vec![mpc_rollouts(&model, &request, 60, 4, step).unwrap(), mpc_rollouts(&model, &request, 40, 4, step + 100).unwrap()];
        leader.apply_rollouts(shares(&parts)).unwrap();
        page.sync(&leader.plan_request(), leader.reached(), shares(&parts)).unwrap();
        assert_eq!(page.plan_request(), leader.plan_request(), "step {step}");
        assert_eq!(page.target(), leader.target());
    }
    assert_eq!(page.steps(), 5.0);
    let start = MpcTargetCell::new(&model, &clips, 3).unwrap().root();
    assert_ne!(leader.root(), start, "the character never moved");
}

#[wasm_bindgen_test]
fn malformed_worker_messages_are_errors() {
    let (model, clips) = load();
    let mut cell = MpcTargetCell::new(&model, &clips, 1).unwrap();
    let request = cell.plan_request();
    assert!(mpc_rollouts(&model, &request[1..], 10, 4, 0).is_err(), "a short state");
    let mut share = mpc_rollouts(&model, &request, 10, 4, 0).unwrap();
    share.pop();
    assert!(cell.apply_rollouts(shares(&[share.clone()])).is_err(), "a truncated share");
    assert!(cell.sync(&request[..request.len() - 1], 0, shares(&[])).is_err(), "a short synced state");
    assert_eq!(cell.steps(), 0.0, "nothing was applied");
}

#[wasm_bindgen_test]
fn settings_are_clamped_to_the_sliders_ranges() {
    let (model, clips) = load();
    let mut mpc = MpcTargetCell::new(&model, &clips, 1).unwrap();
    assert_eq!((mpc.samples(), mpc.horizon()), (200, 4), "the paper's N and H");
    mpc.set_samples(100_000);
    mpc.set_horizon(0);
    assert_eq!((mpc.samples(), mpc.horizon()), (MpcTargetCell::max_samples(), 1));
    let mut walk = RandomWalkCell::new(&model, &clips, 1).unwrap();
    walk.set_count(1000);
    assert_eq!(walk.count(), RandomWalkCell::max_count());
}
