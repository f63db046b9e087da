#!/bin/bash
# One task policy on a decoder: PPO stopped by MINUTES (60) of logged training, then its evaluation. Run again
# after a kill: training resumes from its checkpoint. Each shipped policy's recipe calls this with its settings.
# Usage: recipes/policy.sh NAME TASK [train-policy flags...]
#   Outputs in runs/NAME/: NAME.ckpt.safetensors (with its .csv log and curve), NAME.safetensors (the page's
#   file, written after every update) and NAME-eval.json.
#   MVAE       the decoder (default runs/mvae-motion-range/mvae.safetensors, recipes/mvae.sh)
#   LOW_LEVEL  the Maze's low-level Target policy (default runs/target/target.safetensors)
#   FRAMES     also stop after this many frames (default 100 M: the minutes decide)
#   T          the trainer binary (default target/release/trainer)
set -euo pipefail
cd "$(dirname "$0")/.."
T=${T:-target/release/trainer}
MVAE=${MVAE:-runs/mvae-motion-range/mvae.safetensors}
LOW_LEVEL=${LOW_LEVEL:-runs/target/target.safetensors}
DATASET=runs/locomotion.safetensors
name=$1 task=$2
shift 2
out=runs/$name
mkdir -p "$out"
resume=""
[ -f "$out/$name.ckpt.safetensors" ] && resume="--resume"
# Only the Maze has a low level (the Target's own run would be reading the file it writes).
low=()
[ "$task" = maze ] && low=(--low-level "$LOW_LEVEL")
$T train-policy --task "$task" --mvae "$MVAE" "${low[@]}" --dataset "$DATASET" \
  --out "$out/$name.ckpt.safetensors" --export "$out/$name.safetensors" --frames "${FRAMES:-100000000}" --minutes "${MINUTES:-60}" "$@" $resume
$T eval-policy --task "$task" --mvae "$MVAE" "${low[@]}" --policy "$out/$name.safetensors" --dataset "$DATASET" \
  --json > "$out/$name-eval.json"
