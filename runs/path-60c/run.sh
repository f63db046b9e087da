#!/bin/bash
# runs/path-60g with the learning rate held at 1e-4 (--lr-min 1e-4, no decay): path-60g's return was still rising
# fast at its 60th minute while its lr had decayed to 4e-5 and its KL per update had fallen to 0.014. 10 PPO epochs,
# seed 21, the gemm native decoder. Stops at MINUTES (60) of logged training; resumes from its checkpoint.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/path-60c/path.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task path --lr 1e-4 --lr-min 1e-4 --seed 21 --dataset runs/locomotion.safetensors \
  --out runs/path-60c/path.ckpt.safetensors --export runs/path-60c/path.safetensors --frames 30000000 \
  --minutes "${MINUTES:-60}" $extra
