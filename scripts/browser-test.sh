#!/usr/bin/env bash
# Build the page with trunk, serve dist/ on 127.0.0.1 and run the headless-Chromium test.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"
trunk build --release
source scripts/lib/serve-dist.sh
node tests/browser/e2e.mjs "$url"
# The reliability soak, short: every cell running for a minute, memory flat, nothing reported.
node tests/browser/soak.mjs "$url" 60
