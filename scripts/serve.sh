#!/usr/bin/env bash
# Serve the playground on http://127.0.0.1:8080 (installs the wasm toolchain if missing).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-tools.sh wasm
export PATH="$HOME/.cargo/bin:$PATH"
exec trunk serve --release "$@"
