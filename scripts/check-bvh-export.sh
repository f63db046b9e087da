#!/usr/bin/env bash
# BVH export read by an independent reader (issue 35): `trainer generate` writes 1,000 frames of
# each controller on the shipped assets, and scripts/check_bvh_export.py reads them with the bvhio
# package (pinned in a virtual environment under target/) against the generated poses.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/bvh-check-venv
if [ ! -x "$venv/bin/python" ] || ! cmp -s scripts/bvh-check-requirements.txt "$venv/requirements.txt"; then
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r scripts/bvh-check-requirements.txt
  cp scripts/bvh-check-requirements.txt "$venv/requirements.txt"
fi
cargo build --quiet -p trainer
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for c in random-walk target timed-target joystick path maze; do
  target/debug/trainer generate --controller "$c" --frames 1000 --seed 3 --out "$out/$c.bvh" --features "$out/$c.safetensors" > /dev/null
  "$venv/bin/python" scripts/check_bvh_export.py "$out/$c.bvh" "$out/$c.safetensors"
done
