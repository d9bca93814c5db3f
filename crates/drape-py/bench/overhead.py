"""Python's overhead over the native step, in one sitting.

    python crates/drape-py/bench/overhead.py [--cli target/release/drape] [--size 64] [--seconds 2]

Steps the benchmark scene at N x N from Python (`sim.step(dt)` in a loop) and from the
release command line (`drape run ... --summary -`, whose `wall_seconds` times the same steps
natively), alternating, three rounds each, and reports the best of each and their ratio; then
times reading `sim.positions` (a copy) at N = 128.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import timeit

import drape


def python_seconds(scene, steps, dt):
    sim = scene.simulation()
    started = time.perf_counter()
    for _ in range(steps):
        sim.step(dt)
    return time.perf_counter() - started


def native_seconds(cli, path, seconds, size):
    out = subprocess.run(
        [cli, "run", path, "--resolution", str(size), "--duration", str(seconds), "--fps", "60", "--summary", "-", "--quiet"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    summary = json.loads(out)
    return summary["wall_seconds"], summary["steps"], summary["dt"]


def main():
    parser = argparse.ArgumentParser()
    here = os.path.dirname(os.path.abspath(__file__))
    parser.add_argument("--cli", default=os.path.join(here, "..", "..", "..", "target", "release", "drape"))
    parser.add_argument("--size", type=int, default=64)
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--integrator", default=None, help="override the benchmark's integrator")
    args = parser.parse_args()
    scene = drape.Scene.bench()
    scene.set("cloth.resolution", [args.size, args.size])
    if args.integrator:
        scene.set("solver.integrator", args.integrator)
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "bench.toml")
        scene.save(path)
        native, py = [], []
        for _ in range(3):
            seconds, steps, dt = native_seconds(args.cli, path, args.seconds, args.size)
            native.append(seconds)
            py.append(python_seconds(scene, steps, dt))
    print(f"N = {args.size}, {steps} steps of {dt:.6f} s, {scene.get('solver.integrator')}")
    print(f"native  best {min(native) * 1e3 / steps:8.3f} ms/step   (all: {', '.join(f'{s:.3f}' for s in native)} s)")
    print(f"python  best {min(py) * 1e3 / steps:8.3f} ms/step   (all: {', '.join(f'{s:.3f}' for s in py)} s)")
    print(f"python / native = {min(py) / min(native):.4f}")
    big = drape.Scene.bench()
    big.set("cloth.resolution", [128, 128])
    sim = big.simulation()
    reads = 2000
    per_read = min(timeit.repeat(lambda: sim.positions, number=reads, repeat=5)) / reads
    print(f"sim.positions at N = 128 ({sim.particle_count} particles): {per_read * 1e3:.4f} ms per read (a copy)")


if __name__ == "__main__":
    sys.exit(main())
