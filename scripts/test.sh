#!/usr/bin/env bash
# Run every test: installs what is missing, then native tests, wasm tests under node (both
# builds of the module), and the real-browser test of the page that scripts/serve.sh builds and
# serves from a fresh copy of the tree.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-tools.sh wasm browser
export PATH="$HOME/.cargo/bin:$PATH"
echo "== cargo fmt --check"
cargo fmt --all --check
echo "== cargo clippy, native and wasm32 (warnings are errors)"
cargo clippy --workspace --all-targets -- -D warnings
cargo clippy --target wasm32-unknown-unknown --all-targets -- -D warnings
echo "== cargo test --workspace"
cargo test --workspace
echo "== BVH export read by an independent reader (bvhio)"
bash scripts/check-bvh-export.sh
echo "== wasm-pack test --node"
wasm-pack test --node --release
echo "== wasm-pack test --node, relaxed-simd build (the module of the page and its MPC workers where the browser has relaxed SIMD)"
(source scripts/lib/relaxed.sh && NODE_ARGS=--experimental-wasm-relaxed-simd wasm-pack test --node --release -- --config "$relaxed_config")
echo "== the README's first command (scripts/serve.sh) on a fresh copy of the tree, and the browser test of its page"
bash scripts/browser-test.sh
