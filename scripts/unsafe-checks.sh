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

# Two lanes side by side, one per core: Miri interprets on one thread (the reference
# comparisons alone take about 6 minutes here), and cargo holds a target directory's lock while
# its tests run, so the lanes build into their own. One after the other they took 15 minutes.
# Miri's flags, both lanes: Tree Borrows (rayon's crossbeam-epoch breaks the older Stacked
# Borrows rules with its intrusive lists, not ours), permissive provenance for its
# pointer-integer casts, and ignore-leaks (rayon's pool threads outlive the tests).
miri_flags="-Zmiri-tree-borrows -Zmiri-permissive-provenance -Zmiri-ignore-leaks"
logs=target/unsafe-checks
mkdir -p "$logs"
cargo +nightly miri setup
lane_loom_and_units() {
  echo "== loom: the phase scheduler ($(date +%T))"
  RUSTFLAGS="--cfg loom" CARGO_TARGET_DIR=target/loom \
    cargo test -p drape-sim --lib --release parallel::phases_loom
  echo "== miri: the grid force passes, SIMD loops, scheduler and held contacts ($(date +%T))"
  MIRIFLAGS="$miri_flags" cargo +nightly miri test -p drape-sim --lib -- forces::grid simd:: parallel:: self_collision::held
  echo "== lane done ($(date +%T))"
}
lane_reference() {
  echo "== miri: the fast steps against the plain reference steps, 5 x 5 cloths ($(date +%T))"
  MIRIFLAGS="$miri_flags" CARGO_TARGET_DIR=target/miri-reference cargo +nightly miri test -p drape-sim --test reference
  echo "== lane done ($(date +%T))"
}
lane_loom_and_units > "$logs/loom-and-units.log" 2>&1 &
first=$!
lane_reference > "$logs/reference.log" 2>&1 &
second=$!
failed=0
wait "$first" || failed=1
wait "$second" || failed=1
cat "$logs/loom-and-units.log" "$logs/reference.log"
if [ "$failed" != 0 ]; then
  echo "unsafe checks: FAILED (logs above, and in $logs)" >&2
  exit 1
fi
echo "unsafe checks: all passed ($(date +%T))"
