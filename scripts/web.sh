#!/usr/bin/env bash
# Drape in the browser.
#   bash scripts/web.sh build [--threads]
#       compiles the app to WebAssembly and writes the static site into dist/ (index.html,
#       drape_web.js, drape_web_bg.wasm): serve it with any static file server, e.g.
#       `python3 -m http.server -d dist` (the physics on the page's one thread). --threads adds
#       dist/threads/, the build whose physics runs on rayon's pool of Web Workers, which the
#       page loads where it is cross-origin isolated:
#   bash scripts/web.sh serve [PORT]
#       serves dist/ with the cross-origin isolation headers (COOP/COEP)
#   bash scripts/web.sh test [--threads]
#       builds, serves dist/ on 127.0.0.1 and drives Debian's headless Chromium through web/test
#       (Playwright); with --threads the threaded build too (not in CI: see `threads` below)
# Installs what it needs once: the wasm32 target (rustup), wasm-bindgen-cli at the version
# Cargo.lock pins (into target/tools), for --threads the nightly toolchain's standard library
# sources (the threaded build rebuilds std with atomics: -Z build-std), and for `test` the npm
# packages of web/test.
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
    # At opt-level 1, to compile sooner: its one pass over the module still takes 1.9 s.
    CARGO_PROFILE_RELEASE_OPT_LEVEL=1 \
      cargo install --quiet --root "$tools" wasm-bindgen-cli --version "$bindgen_version"
  fi
}

# wasm-bindgen's JS glue and module, without the names and producers sections (a sixth of the
# module: function names in stack traces, which the page's panic message does not need).
# binaryen's wasm-opt would take off another 7 %, but Debian's (108) writes the externref table's
# export with the wrong index, and binaryen.js from npm takes 3 minutes a module.
bindgen() {
  "$tools/bin/wasm-bindgen" --target web --no-typescript --remove-name-section \
    --remove-producers-section --out-dir "$2" "$1"
}

build() {
  case "${1:-}" in "" | --threads) ;; *) echo "web: unknown option $1 (build [--threads])" >&2; exit 2 ;; esac
  need_tools
  # Cargo.toml's `web` profile: the physics at opt-level 3, the rest for size. DRAPE_WEB_LINT=1
  # (CI) lints drape-app and drape-web for wasm32 as they compile (scripts/clippy-wrapper.sh).
  local lint=()
  if [ -n "${DRAPE_WEB_LINT:-}" ]; then
    lint=(env RUSTC_WORKSPACE_WRAPPER="$PWD/scripts/clippy-wrapper.sh")
  fi
  "${lint[@]}" cargo build --profile web --target wasm32-unknown-unknown -p drape-web
  rm -rf dist.partial
  bindgen target/wasm32-unknown-unknown/web/drape_web.wasm dist.partial
  cp web/index.html dist.partial/
  if [ "${1:-}" = --threads ]; then
    threads
    sed -i 's/<meta name="drape-threads" content="no">/<meta name="drape-threads" content="yes">/' dist.partial/index.html
  fi
  rm -rf dist
  mv dist.partial dist
  echo "web: dist/ written ($(du -sh dist | cut -f1)); serve it with: python3 -m http.server -d dist" \
    "${1:+or, for the threads, bash scripts/web.sh serve}"
}

# The threaded build (`build --threads`), into dist.partial/threads: atomics (and simd128, which
# .cargo/config.toml gives the other build: RUSTFLAGS replaces it), std rebuilt with them on
# nightly, in its own target directory so that neither build invalidates the other; the module
# linked with a shared memory (imported, so that the workers get the page's; up to 4 GiB,
# WebAssembly's most) and the thread-local storage exports wasm-bindgen's thread start-up calls
# (rustc stopped implying these with atomics in 2025, rust-lang/rust#147225). Link arguments go
# to the last crate alone. Not built by default: on two cores it is slower than the build
# without threads, and it doubles the build's time and the site's size (README, "Threads").
threads() {
  if ! rustup +nightly component list --installed 2>/dev/null | grep -q '^rust-src'; then
    rustup toolchain install nightly --profile minimal --component rust-src
  fi
  RUSTFLAGS="-C target-feature=+atomics,+bulk-memory,+mutable-globals,+simd128" \
    cargo +nightly rustc --profile web --target wasm32-unknown-unknown -p drape-web --lib --features threads \
    -Z build-std=panic_abort,std --target-dir target/web-threads -- \
    -C link-arg=--shared-memory -C link-arg=--import-memory -C link-arg=--max-memory=4294967296 \
    -C link-arg=--export=__wasm_init_tls -C link-arg=--export=__tls_size \
    -C link-arg=--export=__tls_align -C link-arg=--export=__tls_base
  bindgen target/web-threads/wasm32-unknown-unknown/web/drape_web.wasm dist.partial/threads
}

# dist/ on 127.0.0.1:PORT with the headers that make the page cross-origin isolated.
serve() {
  [ -f dist/index.html ] || { echo "web: no dist/; run: bash scripts/web.sh build" >&2; exit 1; }
  echo "web: serving dist/ on http://127.0.0.1:${1:-8000}/ (cross-origin isolated: the physics on threads with three cores or more, or ?threads=N)"
  python3 - "${1:-8000}" <<'EOF'
import functools, http.server, sys

class Isolated(http.server.SimpleHTTPRequestHandler):
    def end_headers(self):
        self.send_header("Cross-Origin-Opener-Policy", "same-origin")
        self.send_header("Cross-Origin-Embedder-Policy", "require-corp")
        super().end_headers()

handler = functools.partial(Isolated, directory="dist")
http.server.ThreadingHTTPServer(("127.0.0.1", int(sys.argv[1])), handler).serve_forever()
EOF
}

case "${1:-}" in
  build) build "${2:-}" ;;
  serve) serve "${2:-8000}" ;;
  test)
    build "${2:-}"
    (cd web/test && npm ci --silent --no-audit --no-fund)
    node web/test/browser.mjs dist
    ;;
  *)
    echo "usage: bash scripts/web.sh build [--threads] | serve [PORT] | test [--threads]" >&2
    exit 2
    ;;
esac
