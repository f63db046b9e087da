#!/bin/bash
# The Maze runner over the Target policy of recipes/target.sh: gamma 0.997 (sectors pay late), a wall costing 40
# (at 10 the policy traded walls for sectors), lr 1e-4 decaying to 2e-5, seed 19: the settings that met both Maze
# goals from scratch within 60 minutes before (docs/experiments, maze-60w40).
LOW_LEVEL=${LOW_LEVEL:-runs/target/target.safetensors} \
  exec bash "$(dirname "$0")/policy.sh" maze maze --gamma 0.997 --wall-penalty 40 --lr 1e-4 --lr-min 2e-5 --seed 19
