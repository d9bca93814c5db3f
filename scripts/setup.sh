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
  # The web build (scripts/web.sh) compiles to WebAssembly.
  if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
    rustup target add wasm32-unknown-unknown
  fi
  # The nightly toolchain's Miri checks the unsafe code (scripts/unsafe-checks.sh).
  if ! cargo +nightly miri --version >/dev/null 2>&1; then
    rustup toolchain install nightly --profile minimal --component miri,rust-src
  fi
fi
# System packages: Mesa's software Vulkan (wgpu needs an adapter for offscreen renders and
# the app), Xvfb, xauth, ImageMagick and xdotool for the real-window test, Chromium for the
# web build's browser test (scripts/web.sh test). Python 3 with venv and pip (the Python
# package's tests) and Node.js with npm (the browser test's driver) come with the machine.
packages="mesa-vulkan-drivers xvfb xauth imagemagick xdotool chromium"
missing=""
for p in $packages; do
  dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"
done
if [ -n "$missing" ]; then
  if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
    echo "setup: installing$missing"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >/dev/null
  else
    echo "setup: please install:$missing (Debian/Ubuntu: sudo apt-get install$missing)" >&2
  fi
fi
echo "setup: ok ($(cargo --version))"
