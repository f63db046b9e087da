#!/bin/bash
# The shipped Joystick policy (18 M frames) trained on: its settings (README step 5), at the learning rate it
# ended with (1e-5, the schedule's floor), fresh Adam moments, seed 17 for new episodes. Resumes from its
# checkpoint when there is one.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
start="--init assets/joystick.safetensors"; [ -f runs/joystick-ft/joystick.ckpt.safetensors ] && start="--resume"
exec $T train-policy --task joystick --lr 1e-5 --lr-min 1e-5 --seed 17 --dataset runs/locomotion.safetensors \
  --out runs/joystick-ft/joystick.ckpt.safetensors --export runs/joystick-ft/joystick.safetensors --frames ${FRAMES:-6000000} $start
