#!/bin/bash
# The Maze runner from scratch within the issue's 60 minutes: the task as shipped (wall penalty, starts facing open
# floor), gamma 0.997 as runs/maze-wall, and a learning rate 3.3x the paper's (1e-4 decaying to 2e-5): the paper's
# 3e-5 moved the policy by an approx. KL of only 0.001-0.002 per update. Stops at 60 min of training (--minutes).
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/maze-60/maze.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task maze --gamma 0.997 --lr 1e-4 --lr-min 2e-5 --seed 19 --dataset runs/locomotion.safetensors \
  --out runs/maze-60/maze.ckpt.safetensors --export runs/maze-60/maze.safetensors --frames 30000000 --minutes 60 $extra
