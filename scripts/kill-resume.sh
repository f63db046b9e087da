#!/usr/bin/env bash
# Fault run: `trainer train-mvae` is killed with SIGKILL at random moments (checkpoint writes
# included) TRIES times; after each kill the checkpoint must load (exported to a model file) and
# `--resume` must carry on from its epoch, never an earlier one; then the run is resumed to the
# end and its log must hold every epoch once, in order. Short epochs (320 rollouts, 5 batches) so
# that kills land at every stage of an epoch and the run advances between them.
# Usage: scripts/kill-resume.sh DATASET [TRIES=20]   (a dataset from `trainer import`)
set -euo pipefail
cd "$(dirname "$0")/.."
data=${1:?usage: scripts/kill-resume.sh DATASET [TRIES]}
tries=${2:-20}
trainer=${TRAINER:-target/release/trainer}
[ -x "$trainer" ] || cargo build --release -p trainer
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
ckpt=$dir/mvae.ckpt.safetensors
epochs=2,2,46
total=50
train() { exec "$trainer" train-mvae --dataset "$data" --out "$ckpt" --epochs $epochs --rollouts-per-epoch 320 "$@"; }
epoch_of() { sed -n 's/^resuming .* at epoch \([0-9]*\) of .*/\1/p' "$1"; }

last=0
for k in $(seq "$tries"); do
  extra=(); [ -f "$ckpt" ] && extra=(--resume)
  (train "${extra[@]}") >"$dir/run.log" 2>&1 &
  pid=$!
  # 0.5–10.5 s: start-up, mid-epoch and the checkpoint write after an epoch (an epoch is 1–3 s).
  sleep "$(awk -v r=$RANDOM 'BEGIN { printf "%.2f", 0.5 + 10 * r / 32767 }')"
  kill -9 "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  if [ -f "$ckpt" ]; then
    "$trainer" export-model --checkpoint "$ckpt" --out "$dir/model.safetensors" >/dev/null \
      || { echo "try $k: the checkpoint does not load" >&2; exit 1; }
  fi
  at=$(epoch_of "$dir/run.log")
  if [ -n "$at" ]; then
    [ "$at" -ge "$last" ] || { echo "try $k: resumed at epoch $at after $last" >&2; exit 1; }
    last=$at
  fi
  started=$([ ${#extra[@]} -eq 0 ] && echo "a new run" || { [ -n "$at" ] && echo "resumed at epoch $at" || echo "killed while resuming"; })
  echo "try $k: $started, killed; checkpoint $( [ -f "$ckpt" ] && echo loads || echo 'not written yet')"
done
(train --resume) >"$dir/run.log" 2>&1 || { cat "$dir/run.log" >&2; exit 1; }
at=$(epoch_of "$dir/run.log")
[ -n "$at" ] && [ "$at" -ge "$last" ] || { echo "the last resume started at epoch '$at' after $last" >&2; exit 1; }
grep -q "^done: $total epochs" "$dir/run.log" || { echo "the last resume did not finish" >&2; cat "$dir/run.log" >&2; exit 1; }
want=$(seq -s' ' 1 "$total")
got=$(tail -n +2 "$dir/mvae.ckpt.csv" | cut -d, -f1 | tr '\n' ' ' | sed 's/ $//')
[ "$got" = "$want" ] || { echo "log epochs: $got (want $want)" >&2; exit 1; }
echo "kill -9 and --resume: $tries of $tries kills left a loadable checkpoint; the run finished all $total epochs with each logged once"
