#!/bin/bash
# The Maze runner, second try: starts 5 ft clear of the walls and a discount of 0.997 (a horizon
# of ~11 s, so a wall costs the sectors of the next few seconds); hierarchical on the shipped
# Target policy. Resumes from its checkpoint when there is one.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/maze-g997/maze.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task maze --low-level assets/target.safetensors --gamma 0.997 --dataset runs/locomotion.safetensors \
  --out runs/maze-g997/maze.ckpt.safetensors --export runs/maze-g997/maze.safetensors --frames 15000000 $extra
