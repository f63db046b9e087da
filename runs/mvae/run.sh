#!/bin/bash
# The shipped model: the paper's schedule (20/20/140 epochs of 30,000 rollouts), beta 0.5 (docs/mvae-training.md).
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/mvae/mvae.ckpt.safetensors ] && extra="--resume"
exec $T train-mvae --dataset runs/locomotion.safetensors --out runs/mvae/mvae.ckpt.safetensors --beta 0.5 $extra
