#!/bin/bash
# The MVAE with actions (issue 36): the locomotion and action clips, mirrored, with the motion range's transitions
# (--transitions --run-turns 0.5), walks' and runs' stops into and walks' starts out of the still action clips,
# and each frame's motion type (--motion-types data/subsets/motion-types.txt; docs/mvae-training.md "Acyclic
# actions"); then the paper's full schedule (20/20/140 epochs of 30,000 rollouts of 8 steps, beta 0.5, seed 1),
# its random walks against the locomotion mocap, and the actions triggered (eval-actions, the type forced for the
# paper's 10 steps and for 30). Outputs in
# runs/mvae-actions/. Run again after a kill: the import is kept and training resumes from its checkpoint.
#   DATA   the Bandai-Namco folder (default data/bandai-namco: bash scripts/get-data.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
T=${T:-target/release/trainer}
DATA=${DATA:-data/bandai-namco}
[ -e "$DATA" ] || bash scripts/get-data.sh
OUT=runs/mvae-actions
mkdir -p "$OUT"
[ -f runs/locomotion.safetensors ] || $T import --data "$DATA" --list data/subsets/locomotion.txt --mirror --out runs/locomotion.safetensors
[ -f "$OUT/dataset.safetensors" ] || $T import --data "$DATA" --list data/subsets/locomotion.txt data/subsets/acyclic.txt --mirror \
  --transitions --run-turns 0.5 --motion-types data/subsets/motion-types.txt --out "$OUT/dataset.safetensors" | tee "$OUT/import.txt"
resume=""; [ -f "$OUT/mvae.ckpt.safetensors" ] && resume="--resume"
$T train-mvae --dataset "$OUT/dataset.safetensors" --out "$OUT/mvae.ckpt.safetensors" --export "$OUT/mvae.safetensors" --f16 $resume
$T eval-actions --model "$OUT/mvae.safetensors" --dataset "$OUT/dataset.safetensors" --json > "$OUT/actions-eval.json"
$T eval-actions --model "$OUT/mvae.safetensors" --dataset "$OUT/dataset.safetensors" --json --steps 30 > "$OUT/actions-eval-30.json"
# Locomotion unchanged by the condition: random walks from locomotion (the first type) against the captured locomotion,
# the type the decoder's own prediction (the walks' mix of types is reported) and held at locomotion throughout.
$T eval-mvae --model "$OUT/mvae.ckpt.safetensors" --dataset runs/locomotion.safetensors --frames 1000 --json \
  --speed-plot "$OUT/mvae-speed.svg" > "$OUT/mvae-eval-1000.json"
$T eval-mvae --model "$OUT/mvae.ckpt.safetensors" --dataset runs/locomotion.safetensors --frames 1000 --json \
  --hold-type locomotion > "$OUT/mvae-eval-1000-locomotion.json"
