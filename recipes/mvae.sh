#!/bin/bash
# The MVAE with the motion range (issue 31): the locomotion import with synthesised transitions and half of the
# run clips bent into turns (--transitions --run-turns 0.5, docs/mvae-training.md), then the paper's full schedule (20/20/140 epochs of 30,000
# rollouts of 8 steps, beta 0.5, seed 1), then its evaluation. Outputs in runs/mvae-motion-range/ (the exported
# decoder goes to assets/ when the policies trained on it ship). Run again after a kill: the import is kept and
# training resumes from its checkpoint.
#   DATA   the Bandai-Namco folder (default data/bandai-namco: bash scripts/get-data.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
T=${T:-target/release/trainer}
DATA=${DATA:-data/bandai-namco}
[ -e "$DATA" ] || bash scripts/get-data.sh
OUT=runs/mvae-motion-range
mkdir -p "$OUT"
[ -f runs/locomotion.safetensors ] || $T import --data "$DATA" --list data/subsets/locomotion.txt --mirror --out runs/locomotion.safetensors
[ -f "$OUT/locomotion-transitions.safetensors" ] || $T import --data "$DATA" --list data/subsets/locomotion.txt --mirror \
  --transitions --run-turns 0.5 --out "$OUT/locomotion-transitions.safetensors" | tee "$OUT/import.txt"
resume=""; [ -f "$OUT/mvae.ckpt.safetensors" ] && resume="--resume"
$T train-mvae --dataset "$OUT/locomotion-transitions.safetensors" --out "$OUT/mvae.ckpt.safetensors" \
  --export "$OUT/mvae.safetensors" --f16 $resume
# Measured against the captured clips only (the evaluation leaves synthesised clips out in any case).
$T eval-mvae --model "$OUT/mvae.ckpt.safetensors" --dataset runs/locomotion.safetensors --json \
  --against "$OUT/mvae.safetensors" --speed-plot "$OUT/mvae-speed.svg" > "$OUT/mvae-eval.json"
