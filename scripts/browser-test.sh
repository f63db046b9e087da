#!/usr/bin/env bash
# The README's first command on a fresh clone, and the headless-Chromium test of the page it
# serves: copy the work tree without anything git ignores (no target/, dist/, runs/,
# node_modules/), run scripts/serve.sh in it on a free port, wait until the page and every file it
# loads answer, run tests/browser/e2e.mjs and a one-minute soak against it, then stop it. The copy
# shares this tree's cargo target dir so only the crate itself recompiles; the page is
# `trunk serve --release`'s build, the same as the hosted page's `trunk build --release`, built once.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
clone=$(mktemp -d)
server=""
cleanup() {
  [ -n "$server" ] && kill -- -"$server" 2>/dev/null || true
  rm -rf "$clone"
}
trap cleanup EXIT
git ls-files -z --cached --others --exclude-standard | xargs -0 tar -c -f - | tar -x -C "$clone"
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
log="$root/test-output/serve.log"
mkdir -p "$root/test-output"
# Its own process group, so stopping it stops trunk and its build. The page is built as a plain
# `trunk serve` builds it, never through the test command's clippy-driver (which compiles with
# MIR optimisations off).
(cd "$clone" && CARGO_TARGET_DIR="$root/target" exec setsid env -u RUSTC_WORKSPACE_WRAPPER -u CLIPPY_ARGS bash scripts/serve.sh --port "$port") >"$log" 2>&1 &
server=$!
url="http://127.0.0.1:$port"
echo "serving a fresh copy of the tree at $url (log: $log)"
for _ in $(seq 900); do
  curl -sf "$url/" >/dev/null && break
  if ! kill -0 "$server" 2>/dev/null; then
    echo "scripts/serve.sh exited before serving:" >&2; tail -20 "$log" >&2; exit 1
  fi
  sleep 1
done
for f in / mvae.js mvae_bg.wasm relaxed/mvae.js relaxed/mvae_bg.wasm app.js page.js protocol.js cells/mpc.js worker.js simd.js gpu.js style.css \
         assets/mvae.safetensors assets/clips.safetensors; do
  bytes=$(curl -sf "$url/${f#/}" | wc -c) || { echo "GET /${f#/} failed" >&2; tail -20 "$log" >&2; exit 1; }
  [ "$bytes" -gt 0 ] || { echo "GET /${f#/} is empty" >&2; exit 1; }
  printf '  %-26s %9d bytes\n' "/${f#/}" "$bytes"
done
echo "serve on a fresh copy: ok"
# The page's BVH downloads are read back by the trainer built from this tree.
cargo build --quiet -p trainer
MVAE_TRAINER="${CARGO_TARGET_DIR:-$root/target}/debug/trainer" node tests/browser/e2e.mjs "$url/"
# The reliability soak, short: every cell running for a minute, memory flat, nothing reported.
node tests/browser/soak.mjs "$url/" 60
