"""Ray sweep against the same runs one after another, in one sitting.

    python crates/drape-py/bench/sweep_speedup.py [--size 32] [--duration 2]

Eight runs of the benchmark scene at N x N (bending stiffness x shear stiffness x wind speed,
2 x 2 x 2, each writing no file) one after another in this process, then as Ray tasks on a
local instance (started first and timed apart), twice: the first Ray round includes starting
the worker processes. Reports wall times and the ratio Ray / one after another.
"""

import argparse
import os
import sys
import time

import ray

import drape

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "examples"))
import sweep  # noqa: E402

GRID = {"springs.bending.stiffness": [50.0, 500.0], "springs.shear.stiffness": [2000.0, 5000.0], "wind.speed": [0.0, 6.0]}


def timed(f):
    started = time.perf_counter()
    rows = f()
    assert all(r["stable"] for r in rows), sweep.table(rows)
    return time.perf_counter() - started


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--size", type=int, default=32)
    parser.add_argument("--duration", type=float, default=2.0)
    args = parser.parse_args()
    scene = drape.Scene.bench()
    scene.set("cloth.resolution", [args.size, args.size])
    one_by_one = timed(lambda: sweep.sweep(GRID, scene, args.duration, 60.0, sequential=True))
    started = time.perf_counter()
    ray.init(include_dashboard=False, log_to_driver=False)
    init = time.perf_counter() - started
    cold = timed(lambda: sweep.sweep(GRID, scene, args.duration, 60.0))
    warm = timed(lambda: sweep.sweep(GRID, scene, args.duration, 60.0))
    ray.shutdown()
    again = timed(lambda: sweep.sweep(GRID, scene, args.duration, 60.0, sequential=True))
    best = min(one_by_one, again)
    print(f"8 runs of the {args.size} x {args.size} benchmark, {args.duration} s each, {os.cpu_count()} cores")
    print(f"one after another: {one_by_one:.2f} s, {again:.2f} s")
    print(f"ray.init: {init:.2f} s; on Ray: {cold:.2f} s (workers starting), {warm:.2f} s (warm)")
    print(f"Ray / one after another: {cold / best:.2f} (with worker start), {warm / best:.2f} (warm)")


if __name__ == "__main__":
    main()
