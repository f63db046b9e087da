#!/usr/bin/env bash
# Idempotent installer for every tool the project needs. Skips what is present.
# Usage: scripts/install-tools.sh [wasm] [browser]
#   wasm    : wasm32 target, wasm-bindgen-cli (with its test runner), trunk, binaryen (wasm-opt)
#   browser : Debian chromium + npm playwright-core (for the browser test)
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"

WASM_BINDGEN_VERSION=0.2.130
TRUNK_VERSION='~0.21'
BINARYEN_VERSION=123.0.0

log() { printf '\033[1;34m[install]\033[0m %s\n' "$*"; }

want_wasm=0; want_browser=0
for a in "$@"; do
  case "$a" in
    wasm) want_wasm=1 ;;
    browser) want_browser=1 ;;
    *) echo "unknown component: $a" >&2; exit 2 ;;
  esac
done

# The test command lints with clippy and checks the format (both in rustup's default profile, not in its minimal one).
for c in clippy:clippy fmt:rustfmt; do
  if ! cargo "${c%%:*}" --version >/dev/null 2>&1; then
    log "adding rust component ${c#*:}"
    rustup component add "${c#*:}"
  fi
done

if [ "$want_wasm" = 1 ]; then
  if ! rustup target list --installed | grep -q '^wasm32-unknown-unknown$'; then
    log "adding rust target wasm32-unknown-unknown"
    rustup target add wasm32-unknown-unknown
  fi
  # Both tools are built from source (crates.io is what these machines reach), which is most of a
  # fresh machine's test time. They never download (trunk runs offline), so neither needs TLS:
  # without their default features they skip the rustls crypto back end (aws-lc-sys, a C build
  # of its own). They only drive other programs, so opt-level 1 without LTO serves, and compiles
  # faster than the release profile (DEVELOPERS.md has the times).
  tool_profile=(CARGO_PROFILE_RELEASE_OPT_LEVEL=1 CARGO_PROFILE_RELEASE_LTO=false CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16
    CARGO_PROFILE_RELEASE_DEBUG=false)
  # wasm-bindgen-cli must match the wasm-bindgen crate exactly; --locked fails (a locked dep is gone).
  # It brings wasm-bindgen-test-runner, which runs the wasm tests under node.
  if ! wasm-bindgen --version 2>/dev/null | grep -q "$WASM_BINDGEN_VERSION" \
      || ! wasm-bindgen-test-runner --version 2>/dev/null | grep -q "$WASM_BINDGEN_VERSION"; then
    log "installing wasm-bindgen-cli $WASM_BINDGEN_VERSION"
    env "${tool_profile[@]}" cargo install wasm-bindgen-cli --version "$WASM_BINDGEN_VERSION" --no-default-features --force
  fi
  # trunk 0.22 needs a newer rustc than these machines have.
  if ! trunk --version 2>/dev/null | grep -q ' 0\.21\.'; then
    log "installing trunk $TRUNK_VERSION"
    env "${tool_profile[@]}" cargo install --locked trunk --version "$TRUNK_VERSION" --no-default-features --force
  fi
  # trunk (offline) takes wasm-opt from PATH only, and Debian's binaryen (v108) emits broken
  # modules: the npm build of binaryen 123 goes to ~/.cargo/bin beside trunk, so a plain
  # `trunk serve` finds it.
  if ! "$HOME/.cargo/bin/wasm-opt" --version 2>/dev/null | grep -q 'version_123'; then
    log "installing binaryen $BINARYEN_VERSION (wasm-opt) into ~/.cargo"
    npm install --global --prefix "$HOME/.cargo" --no-audit --no-fund "binaryen@$BINARYEN_VERSION"
  fi
fi

if [ "$want_browser" = 1 ]; then
  if ! [ -x /usr/bin/chromium ]; then
    log "installing Debian chromium"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  fi
  if ! [ -d node_modules/playwright-core ]; then
    log "installing npm dev tools (playwright-core; it never downloads a browser)"
    npm install --no-audit --no-fund
  fi
fi
