#!/usr/bin/env bash
# The Python package's tests: builds the `drape` wheel (maturin), installs it into a
# fresh virtual environment with the pinned test requirements (NumPy, pytest, Ray), and runs
# pytest on crates/drape-py/tests — the API, errors, array shapes, bit-for-bit agreement with
# the `drape` command line (built here if missing), the GIL released, and a 4-task Ray sweep.
# Called by .ci/run; needs python3 (>= 3.9) with venv and pip, and PyPI.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="$PWD/target/py-venv"
rm -rf "$venv" target/wheels
python3 -m venv "$venv"
"$venv/bin/pip" install -q --disable-pip-version-check -r crates/drape-py/requirements-test.txt
# The dev profile (the physics at opt-level 2, as the tests' own build), so that the wheel
# reuses that build's dependencies: a release wheel compiled them all again (this stage took
# 6.4 min in CI then, 2.0-2.6 now). Users' `pip install` builds release.
"$venv/bin/maturin" build --profile dev --quiet -m crates/drape-py/Cargo.toml --out target/wheels
"$venv/bin/pip" install -q --disable-pip-version-check --no-deps target/wheels/drape-*.whl
# The binary `cargo test --workspace` builds (same features: no rebuild after it).
cargo test --workspace --no-run --quiet
export DRAPE_CLI="$PWD/target/debug/drape"
# Run from outside the source tree so that the installed wheel is what gets imported.
cd target
"$venv/bin/python" -m pytest -q -p no:cacheprovider ../crates/drape-py/tests
