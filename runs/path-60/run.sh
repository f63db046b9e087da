#!/bin/bash
# The Path follower from scratch within the issue's 60 minutes: paper settings but a learning rate 3.3x the paper's
# (1e-4 decaying by 0.99 per update to 2e-5), as runs/maze-60; stops at 60 min of training (--minutes).
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/path-60/path.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task path --lr 1e-4 --lr-min 2e-5 --seed 21 --dataset runs/locomotion.safetensors \
  --out runs/path-60/path.ckpt.safetensors --export runs/path-60/path.safetensors --frames 30000000 --minutes 60 $extra
