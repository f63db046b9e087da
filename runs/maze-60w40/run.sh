#!/bin/bash
# runs/maze-60 with a wall costing 40 rather than 10. That run's policy met both goals at 25 min (update 23: walls
# 16 %, 2.1x the random walk's sectors, 100 episodes) and then traded walls for sectors as the reward asks (60 min:
# walls 47 %, 5.5x): running into the open earns +13.5 where its walls cost -3.1. At 40 they cost more than it earns.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/maze-60w40/maze.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task maze --wall-penalty 40 --gamma 0.997 --lr 1e-4 --lr-min 2e-5 --seed 19 --dataset runs/locomotion.safetensors \
  --out runs/maze-60w40/maze.ckpt.safetensors --export runs/maze-60w40/maze.safetensors --frames 30000000 --minutes 60 $extra
