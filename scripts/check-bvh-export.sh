#!/usr/bin/env bash
# BVH export read by an independent reader (issue 35): `trainer generate` writes 1,000 frames of
# each controller on the shipped assets, and scripts/check_bvh_export.py reads them with the bvhio
# package (pinned in a virtual environment under target/) against the generated poses. Where the
# package cannot be installed (no network), the script's own numpy reader reads them instead.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/bvh-check-venv
reader=()
if [ ! -x "$venv/bin/python" ] || ! cmp -s scripts/bvh-check-requirements.txt "$venv/requirements.txt"; then
  rm -rf "$venv"
  if python3 -m venv "$venv" && "$venv/bin/pip" install --quiet --disable-pip-version-check --timeout 30 -r scripts/bvh-check-requirements.txt; then
    cp scripts/bvh-check-requirements.txt "$venv/requirements.txt"
  else
    echo "bvhio could not be installed: reading with scripts/check_bvh_export.py's own reader (numpy)"
    rm -rf "$venv"
  fi
fi
python=$venv/bin/python
[ -x "$python" ] || { python=python3; reader=(--own-reader); }
cargo build --quiet -p trainer
trainer=${CARGO_TARGET_DIR:-target}/debug/trainer
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for c in random-walk target timed-target joystick path maze; do
  "$trainer" generate --controller "$c" --frames 1000 --seed 3 --out "$out/$c.bvh" --features "$out/$c.safetensors" > /dev/null
  "$python" scripts/check_bvh_export.py "$out/$c.bvh" "$out/$c.safetensors" "${reader[@]}"
done
