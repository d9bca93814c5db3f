#!/usr/bin/env bash
# A rustc wrapper (RUSTC_WORKSPACE_WRAPPER) that lints the browser's own crates while the web
# build compiles them: CI's `bash scripts/web.sh test` sets it with DRAPE_WEB_LINT=1, so that the
# wasm32 code (drape-app's and drape-web's `cfg(target_arch = "wasm32")` paths) is linted with
# `-D warnings` without a second compilation of every dependency for wasm32 (`cargo clippy
# --target wasm32-unknown-unknown` took 4 minutes of CI). Only drape-app and drape-web go through
# clippy-driver: it compiles without MIR optimisations, which made the physics (drape-sim) 1.7x
# slower when every workspace crate went through it.
rustc="$1"
shift
case " $* " in
  *" --crate-name drape_app "* | *" --crate-name drape_web "*)
    CLIPPY_ARGS="-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__" exec clippy-driver "$rustc" "$@" ;;
  *) exec "$rustc" "$@" ;;
esac
