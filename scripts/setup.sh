#!/usr/bin/env bash
# Installs what a fresh Debian machine needs to build and test Drape. Safe to run repeatedly.
# Needs: a Rust toolchain (1.95) from rustup. Installs the rustfmt and clippy components.
set -euo pipefail

if ! command -v cargo >/dev/null; then
  echo "setup: cargo not found; install Rust 1.95 with rustup first" >&2
  exit 1
fi
if command -v rustup >/dev/null; then
  installed=$(rustup component list --installed 2>/dev/null || true)
  for component in rustfmt clippy; do
    if ! grep -q "^$component" <<<"$installed"; then
      rustup component add "$component"
    fi
  done
fi
echo "setup: ok ($(cargo --version))"
