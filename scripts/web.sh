#!/usr/bin/env bash
# Drape in the browser.
#   bash scripts/web.sh build   compiles the app to WebAssembly and writes the static site into
#                               dist/ (index.html, drape_web.js, drape_web_bg.wasm): serve it with
#                               any static file server, e.g. `python3 -m http.server -d dist`
#   bash scripts/web.sh test    builds, serves dist/ on 127.0.0.1 and drives Debian's headless
#                               Chromium through web/test (Playwright)
# Installs what it needs once: the wasm32 target (rustup), wasm-bindgen-cli at the version
# Cargo.lock pins (into target/tools), and for `test` the npm packages of web/test.
set -euo pipefail
cd "$(dirname "$0")/.."

tools="$PWD/target/tools"
bindgen_version=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"$/\1/p')

need_tools() {
  if command -v rustup >/dev/null && ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
    rustup target add wasm32-unknown-unknown
  fi
  if ! "$tools/bin/wasm-bindgen" --version 2>/dev/null | grep -qF " $bindgen_version"; then
    echo "web: installing wasm-bindgen-cli $bindgen_version into $tools"
    cargo install --quiet --root "$tools" wasm-bindgen-cli --version "$bindgen_version"
  fi
}

build() {
  need_tools
  cargo build --release --target wasm32-unknown-unknown -p drape-web
  rm -rf dist.partial
  "$tools/bin/wasm-bindgen" --target web --no-typescript --out-dir dist.partial \
    target/wasm32-unknown-unknown/release/drape_web.wasm
  cp web/index.html dist.partial/
  rm -rf dist
  mv dist.partial dist
  echo "web: dist/ written ($(du -sh dist | cut -f1)); serve it with: python3 -m http.server -d dist"
}

case "${1:-}" in
  build) build ;;
  test)
    build
    (cd web/test && npm ci --silent --no-audit --no-fund)
    node web/test/browser.mjs dist
    ;;
  *)
    echo "usage: bash scripts/web.sh build|test" >&2
    exit 2
    ;;
esac
