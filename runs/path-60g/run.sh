#!/bin/bash
# runs/path-60 again (10 PPO epochs, lr 1e-4 decaying to 2e-5, seed 21) from scratch on the gemm native decoder,
# the clean comparison with runs/path-e5 (5 epochs) by minutes of training. Stops at MINUTES (60) of logged
# training; resumes from its checkpoint.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/path-60g/path.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task path --lr 1e-4 --lr-min 2e-5 --seed 21 --dataset runs/locomotion.safetensors \
  --out runs/path-60g/path.ckpt.safetensors --export runs/path-60g/path.safetensors --frames 30000000 \
  --minutes "${MINUTES:-60}" $extra
