#!/bin/bash
# The Path follower at walking and running paces (issue 31): each episode's pace along the figure 8 is drawn from
# 0.9-1.8 × its 1.55 m/s (1.4-2.8 m/s; the evaluation's running lap is 2.5 m/s). 10 PPO epochs, lr held at 1e-4.
exec bash "$(dirname "$0")/policy.sh" path path --path-rates 0.9,1.8 --lr 1e-4 --lr-min 1e-4 --seed 21
