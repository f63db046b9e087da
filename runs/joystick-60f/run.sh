#!/bin/bash
# runs/joystick-e5's settings (5 PPO epochs, lr 1e-4 decaying by 0.99 per update to 2e-5) with another seed (22),
# on a host that ran bench-policy at 9,532 frames/s end to end where joystick-e5's ran 3,052: what the same 60
# minutes give when the machine is as fast as the one the shipped base run had. Stops at MINUTES (60) of logged
# training; resumes from its checkpoint.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/joystick-60f/joystick.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task joystick --epochs 5 --lr 1e-4 --lr-min 2e-5 --seed 22 --dataset runs/locomotion.safetensors \
  --out runs/joystick-60f/joystick.ckpt.safetensors --export runs/joystick-60f/joystick.safetensors --frames 80000000 \
  --minutes "${MINUTES:-60}" $extra
