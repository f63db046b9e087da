#!/bin/bash
# The shipped Maze runner: the first one (27.3 M frames, maze-base.safetensors here, trained before the task had
# its wall penalty) trained on for 90 updates with the penalty (10) and starts facing 15 ft of open floor.
# README step 5's settings (gamma 0.997), seed 17 for new episodes. Resumes from its checkpoint when there is one.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
start="--init runs/maze-wall/maze-base.safetensors"; [ -f runs/maze-wall/maze.ckpt.safetensors ] && start="--resume"
exec $T train-policy --task maze --gamma 0.997 --seed 17 --dataset runs/locomotion.safetensors --out runs/maze-wall/maze.ckpt.safetensors \
  --export runs/maze-wall/maze.safetensors --frames ${FRAMES:-13500000} $start
