#!/bin/bash
# The shipped Joystick settings (README step 5, ft/frame speed term, seed 16) trained twice as long,
# 36 M frames: the run is deterministic, so its first 150 updates reproduce assets/joystick.safetensors
# (update 1 and 2 returned 482.81 and 500.44, as its log). Resumes from its checkpoint when there is one.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/joystick-36m/joystick.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task joystick --dataset runs/locomotion.safetensors --out runs/joystick-36m/joystick.ckpt.safetensors \
  --export runs/joystick-36m/joystick.safetensors --frames 36000000 $extra
