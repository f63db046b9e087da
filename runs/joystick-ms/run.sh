#!/bin/bash
# The Joystick policy (paper defaults: 100 characters, 10 epochs of minibatches of 1000, lr 3e-5 -> 1e-5);
# resumes from its checkpoint when there is one.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/joystick-ms/joystick.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task joystick --dataset runs/locomotion.safetensors --out runs/joystick-ms/joystick.ckpt.safetensors \
  --export runs/joystick-ms/joystick.safetensors --frames 18000000 $extra
