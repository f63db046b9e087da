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
step "cargo clippy, native and wasm32 (warnings are errors)"
cargo clippy --workspace --all-targets -- -D warnings
cargo clippy --target wasm32-unknown-unknown --all-targets -- -D warnings
step "cargo test --workspace"
cargo test --workspace
step "BVH export read by an independent reader (bvhio)"
bash scripts/check-bvh-export.sh
# The wasm tests (tests/web.rs) under node, as wasm-bindgen-test's runner runs them.
wasm_test() {
  CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=wasm-bindgen-test-runner WASM_BINDGEN_TEST_ONLY_NODE=1 \
    cargo test -p mvae --target wasm32-unknown-unknown --release "$@"
}
step "wasm tests under node, simd128 build"
wasm_test
step "wasm tests under node, relaxed-simd build (the module of the page and its MPC workers where the browser has relaxed SIMD)"
(source scripts/lib/relaxed.sh && NODE_ARGS=--experimental-wasm-relaxed-simd wasm_test --config "$relaxed_config")
step "the README's first command (scripts/serve.sh) on a fresh copy of the tree, and the browser test of its page"
bash scripts/browser-test.sh
step ""
