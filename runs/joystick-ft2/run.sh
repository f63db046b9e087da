#!/bin/bash
# The Joystick fine-tune of runs/joystick-ft (50 updates at lr 1e-5, plateaued at 1.51-1.56 s) trained on at twice
# that learning rate (2e-5, decaying 0.99 per update to the 1e-5 floor), fresh Adam moments, seed 18 for new
# episodes. Resumes from its checkpoint when there is one.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
start="--init runs/joystick-ft/joystick.safetensors"; [ -f runs/joystick-ft2/joystick.ckpt.safetensors ] && start="--resume"
exec $T train-policy --task joystick --lr 2e-5 --lr-min 1e-5 --seed 18 --dataset runs/locomotion.safetensors \
  --out runs/joystick-ft2/joystick.ckpt.safetensors --export runs/joystick-ft2/joystick.safetensors --frames ${FRAMES:-4800000} $start
