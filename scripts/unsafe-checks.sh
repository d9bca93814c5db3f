#!/usr/bin/env bash
# Checks drape-sim's unsafe and lock-free code with the tools made for it (called by .ci/run):
#  1. loom: every interleaving (within a preemption bound) of the phase scheduler's threads,
#     claim / wait / chain protocol, data races on what the parts write, and liveness.
#  2. Miri: undefined behaviour (aliasing under Tree Borrows, out-of-bounds, uninitialised
#     reads, data races between threads) in the fast paths' unsafe code, on small cloths:
#     the grid force passes, the SIMD loops, the scheduler's tests, and the fast steps
#     against the plain reference steps.
# Each builds in its own target directory (other flags than the workspace build's).
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== loom: the phase scheduler ($(date +%T))"
RUSTFLAGS="--cfg loom" CARGO_TARGET_DIR=target/loom \
  cargo test -p drape-sim --lib --release parallel::phases_loom

echo "== miri: the unsafe paths on small cloths ($(date +%T))"
# Tree Borrows: rayon's crossbeam-epoch breaks the older Stacked Borrows rules (its intrusive
# lists), not ours; permissive provenance for its pointer-integer casts; rayon's pool threads
# outlive the tests (ignore-leaks).
MIRIFLAGS="-Zmiri-tree-borrows -Zmiri-permissive-provenance -Zmiri-ignore-leaks" \
  cargo +nightly miri test -p drape-sim --lib --test reference -- forces::grid simd:: parallel:: reference self_collision::held
