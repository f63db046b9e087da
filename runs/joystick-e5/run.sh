#!/bin/bash
# Joystick from scratch within the issue's 60 minutes with 5 PPO epochs per update (runs/path-e5 learned more per
# minute than 10 epochs did once the native decoder was gemm's), otherwise as runs/joystick-60: lr 1e-4 decaying by
# 0.99 per update to 2e-5, seed 20. Stops at 60 min of logged training (MINUTES); resumes from its checkpoint.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/joystick-e5/joystick.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task joystick --epochs 5 --lr 1e-4 --lr-min 2e-5 --seed 20 --dataset runs/locomotion.safetensors \
  --out runs/joystick-e5/joystick.ckpt.safetensors --export runs/joystick-e5/joystick.safetensors --frames 30000000 \
  --minutes "${MINUTES:-60}" $extra
