#!/bin/bash
# The Joystick on the decoder with actions (issue 36, recipes/mvae-actions.sh), with recipes/joystick.sh's settings,
# then the actions triggered under it: eval-actions --joystick, the Joystick asked to walk before and after each
# action (back to locomotion as the issue measures it). Outputs in runs/joystick-actions/ and
# runs/mvae-actions/actions-eval-joystick.json. Run again after a kill: training resumes from its checkpoint.
set -euo pipefail
cd "$(dirname "$0")/.."
export T=${T:-target/release/trainer}
OUT=runs/mvae-actions
MVAE=$OUT/mvae.safetensors NAME=joystick-actions bash recipes/joystick.sh
$T eval-actions --model "$OUT/mvae.safetensors" --dataset "$OUT/dataset.safetensors" \
  --joystick runs/joystick-actions/joystick-actions.safetensors --json > "$OUT/actions-eval-joystick.json"
