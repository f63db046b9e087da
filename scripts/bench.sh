#!/usr/bin/env bash
# Speed benchmarks (numbers, not tests): native decoder and MPC, wasm decoder and MPC under node
# with 1..k worker threads. Training throughput: `target/release/trainer bench-train --dataset FILE`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-tools.sh wasm
export PATH="$HOME/.cargo/bin:$PWD/node_modules/.bin:$PATH"
cargo build --release -p trainer
target/release/trainer bench-decoder --model assets/mvae.safetensors --clips assets/clips.safetensors
trunk build --release
node tests/bench/bench.mjs dist "${1:-4}"
