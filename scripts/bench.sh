#!/usr/bin/env bash
# Speed benchmarks (numbers, not tests): native decoder and MPC; wasm decoder and MPC under node
# with 1..k worker threads, for the simd128 and the relaxed-simd build; and the page's MPC cell
# in headless Chromium with 0..k Web Workers.
# Training throughput: `target/release/trainer bench-train --dataset FILE`.
# Usage: bash scripts/bench.sh [max_workers]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-tools.sh wasm browser
export PATH="$HOME/.cargo/bin:$PATH"
cargo build --release -p trainer
target/release/trainer bench-decoder --model assets/mvae.safetensors --clips assets/clips.safetensors
trunk build --release
node tests/bench/bench.mjs dist "${1:-4}"
node --experimental-wasm-relaxed-simd tests/bench/bench.mjs dist "${1:-4}" dist/relaxed
source scripts/lib/serve-dist.sh
node tests/bench/page.mjs "$url" "${1:-4}"
