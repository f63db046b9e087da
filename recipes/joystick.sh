#!/bin/bash
# The Joystick (issue 31: direction and speed together). The speed error costs 0.5 per m/s in the reward's exponent
# (a 1 m/s error as much as a 60° heading error; the authors' ft/frame, 0.109, left the speed nearly free and
# m/s, 1.0, hid the heading at 18 M frames). 5 PPO epochs, lr 1e-4 decaying to 2e-5: the settings that met the
# direction goal within 60 minutes before. NAME (default joystick) names the run's folder and files.
exec bash "$(dirname "$0")/policy.sh" "${NAME:-joystick}" joystick --speed-weight 0.5 --epochs 5 --lr 1e-4 --lr-min 2e-5 --seed 22
