#!/bin/bash
# runs/joystick-e5 with 3 PPO epochs per update (same lr 1e-4 decaying to 2e-5, seed 20): runs/joystick-e5 learned
# as much per update as the paper's 10 epochs, so do fewer epochs still keep up per update, and so gain per minute?
# Compared with runs/joystick-e5 by update and by minute. Stops at MINUTES (60) of logged training; resumes.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/joystick-e3/joystick.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task joystick --epochs 3 --lr 1e-4 --lr-min 2e-5 --seed 20 --dataset runs/locomotion.safetensors \
  --out runs/joystick-e3/joystick.ckpt.safetensors --export runs/joystick-e3/joystick.safetensors --frames 30000000 \
  --minutes "${MINUTES:-60}" $extra
