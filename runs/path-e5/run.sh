#!/bin/bash
# The Path follower with half the paper's PPO epochs (5 instead of 10), otherwise as runs/path-60 (lr 1e-4
# decaying to 2e-5, seed 21): does more updates per minute of training beat more epochs per update? Compared
# by return against frames and against minutes of training with runs/path-60 (docs/policies.md).
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/path-e5/path.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task path --epochs 5 --lr 1e-4 --lr-min 2e-5 --seed 21 --dataset runs/locomotion.safetensors \
  --out runs/path-e5/path.ckpt.safetensors --export runs/path-e5/path.safetensors --frames 30000000 --minutes ${MINUTES:-60} $extra
