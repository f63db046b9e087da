#!/bin/bash
# The Target policy with the paper's PPO settings (lr 3e-5 decaying to 1e-5, 10 epochs, energy weight 0.8),
# seed 16, within 60 minutes. Its policy file is the Maze's low level (recipes/maze.sh).
exec bash "$(dirname "$0")/policy.sh" target target --seed 16
