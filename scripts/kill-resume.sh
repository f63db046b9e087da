#!/usr/bin/env bash
# Fault run: `trainer train-mvae` is killed with SIGKILL at random moments (checkpoint writes
# included) TRIES times; after each kill the checkpoint must load (exported to a model file) and
# `--resume` must carry on from its epoch, never an earlier one; then the run is resumed to the
# end and its log must hold every epoch once, in order. Short epochs (320 rollouts of a small
# network's worth of batches) so that kills land at every stage of an epoch.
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
epochs=2,2,12
total=16
train() { "$trainer" train-mvae --dataset "$data" --out "$ckpt" --epochs $epochs --rollouts-per-epoch 320 "$@"; }
epoch_of() { sed -n 's/^resuming .* at epoch \([0-9]*\) of .*/\1/p' "$1"; }

last=0
for k in $(seq "$tries"); do
  extra=(); [ -f "$ckpt" ] && extra=(--resume)
  train "${extra[@]}" >"$dir/run.log" 2>&1 &
  pid=$!
  # 0.3–3.3 s: start-up, mid-epoch and the checkpoint write after each epoch.
  sleep "$(awk -v r=$RANDOM 'BEGIN { printf "%.2f", 0.3 + 3 * r / 32767 }')"
  kill -9 "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  if [ -f "$ckpt" ]; then
    "$trainer" export-model --checkpoint "$ckpt" --out "$dir/model.safetensors" >/dev/null \
      || { echo "try $k: the checkpoint does not load" >&2; exit 1; }
  fi
  if [ ${#extra[@]} -gt 0 ]; then
    at=$(epoch_of "$dir/run.log")
    [ -n "$at" ] || { echo "try $k: --resume did not start:" >&2; cat "$dir/run.log" >&2; exit 1; }
    [ "$at" -ge "$last" ] || { echo "try $k: resumed at epoch $at after $last" >&2; exit 1; }
    last=$at
  fi
  echo "try $k: killed; checkpoint $( [ -f "$ckpt" ] && echo loads || echo 'not written yet'), resumed at epoch ${at:-1}"
done
train --resume >"$dir/run.log" 2>&1 || { cat "$dir/run.log" >&2; exit 1; }
grep -q "^done: $total epochs" "$dir/run.log" || { echo "the last resume did not finish" >&2; cat "$dir/run.log" >&2; exit 1; }
want=$(seq -s' ' 1 "$total")
got=$(tail -n +2 "$dir/mvae.ckpt.csv" | cut -d, -f1 | tr '\n' ' ' | sed 's/ $//')
[ "$got" = "$want" ] || { echo "log epochs: $got (want $want)" >&2; exit 1; }
echo "kill -9 and --resume: $tries of $tries kills left a loadable checkpoint; the run finished all $total epochs with each logged once"
