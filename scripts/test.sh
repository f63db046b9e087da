#!/usr/bin/env bash
# Run every test: installs what is missing, then native tests, wasm tests under node (both
# builds of the module), and the real-browser test of the page that scripts/serve.sh builds and
# serves from a fresh copy of the tree. Each step prints how long it took (CI's budget: 40 min).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
step_start=$start
step() {
  local now; now=$(date +%s)
  [ -n "${step_name:-}" ] && printf '   (%s: %d s; %d s in all)\n' "$step_name" $((now - step_start)) $((now - start))
  step_name=$1; step_start=$now
  [ -n "$step_name" ] && echo "== $step_name"
  return 0
}
step "install the tools that are missing"
bash scripts/install-tools.sh wasm browser
export PATH="$HOME/.cargo/bin:$PATH"
step "cargo fmt --check"
cargo fmt --all --check
# Clippy lints every build below, warnings as errors: the workspace's own crates compile through
# clippy-driver, as `cargo clippy -- -D warnings` has them checked, so each is built once with its
# lints instead of once more by a check build of its own (two of them, native and wasm32, took 8
# of CI's minutes). CLIPPY_ARGS is how cargo-clippy hands its `-- ARGS` to the driver.
export RUSTC_WORKSPACE_WRAPPER=clippy-driver
export CLIPPY_ARGS=-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__
step "cargo test --workspace (every target linted by clippy)"
cargo test --workspace
step "BVH export read by an independent reader (bvhio)"
bash scripts/check-bvh-export.sh
# The wasm tests (tests/wasm.rs, tests/web.rs) under node, as wasm-bindgen-test's runner runs
# them. Only those two targets: the others hold native #[test]s, which the runner does not run.
wasm_test() {
  CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=wasm-bindgen-test-runner WASM_BINDGEN_TEST_ONLY_NODE=1 \
    cargo test -p mvae --target wasm32-unknown-unknown --release --test wasm --test web "$@"
}
step "wasm tests under node, simd128 build (linted by clippy)"
wasm_test
step "wasm tests under node, relaxed-simd build (the module of the page and its MPC workers where the browser has relaxed SIMD)"
(source scripts/lib/relaxed.sh && NODE_ARGS=--experimental-wasm-relaxed-simd wasm_test --config "$relaxed_config")
step "the README's first command (scripts/serve.sh) on a fresh copy of the tree, and the browser test of its page"
bash scripts/browser-test.sh
step ""
