#!/bin/bash
# runs/path-60c's exact command stopped at update 176 (--frames 21120000), where path-60c's logged time passed 43
# minutes: the policy a host 40 % slower would have ended its 60 minutes with. Training is deterministic given the
# seed and the groups, so its log must match path-60c's row by row (check with the CSVs) and its policy is
# path-60c's at update 176. Resumes from its checkpoint.
cd "$(dirname "$0")/../.."
T=${T:-target/release/trainer}
extra=""; [ -f runs/path-60c-u176/path.ckpt.safetensors ] && extra="--resume"
exec $T train-policy --task path --lr 1e-4 --lr-min 1e-4 --seed 21 --dataset runs/locomotion.safetensors \
  --out runs/path-60c-u176/path.ckpt.safetensors --export runs/path-60c-u176/path.safetensors --frames 21120000 $extra
