"""A parameter sweep of Drape simulations on Ray: every combination of scene keys is one Ray
task that simulates, writes its dataset (.npz) and returns a summary; a table of results at
the end.

    python examples/sweep.py                       # 2 x 2 x 2 sweep on a local Ray instance
    python examples/sweep.py --param springs.bending.stiffness=5,50,500 \\
        --param wind.speed=0,4,8 --param cloth.resolution=[32,32],[64,64] --out sweep-out
    python examples/sweep.py --address auto        # on a running Ray cluster (ray start ...)
    python examples/sweep.py --sequential          # the same runs one after another, no Ray

`ray.init()` with no address starts a local cluster with one worker per core; with
`--address` (or RAY_ADDRESS) the same script submits to an existing cluster unchanged. Each
worker steps its simulation on one thread (drape.set_threads(1) in the task): the
parallelism is across tasks. Output files go to --out, which on a real cluster must be a folder every node can
write (a shared file system), or each node keeps its own.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
from typing import Any, Dict, Iterable, List, Optional, Sequence

import drape

DEFAULT_GRID = {
    "springs.bending.stiffness": [50.0, 500.0],
    "wind.speed": [0.0, 6.0],
    "cloth.resolution": [[16, 16], [24, 24]],
}


def combinations(grid: Dict[str, Sequence[Any]]) -> List[Dict[str, Any]]:
    """Every combination of the grid's values, one dict of scene keys each."""
    keys = list(grid)
    return [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))]


def simulate(
    scene_toml: str, keys: Dict[str, Any], duration: float, fps: float, out: Optional[str], name: str, one_thread: bool = False
) -> Dict[str, Any]:
    """One run: the scene with `keys` set, simulated and (with `out`) saved as `name`.npz.
    `one_thread` (Ray tasks) steps on one thread: settable until this process first steps a
    simulation, which in a Ray worker is its first task."""
    if one_thread:
        try:
            drape.set_threads(1)
        except RuntimeError:
            pass  # this worker's pool is already running: an earlier task set it
    started = time.perf_counter()
    row: Dict[str, Any] = dict(keys)
    try:
        scene = drape.Scene.from_toml(scene_toml)
        for key, value in keys.items():
            scene.set(key, value)
        if "wind.speed" in keys:
            scene.set("wind.enabled", True)
        if out:
            data = drape.save_npz(os.path.join(out, f"{name}.npz"), scene, duration, fps)
        else:
            data = drape.dataset(scene, duration, fps)
        row.update(
            stable=True,
            particles=int(data["world_pos"].shape[1]),
            final_max_stretch=float(data["max_stretch"][-1]),
            lowest_com=float(data["center_of_mass"][:, 1].min()),
            final_kinetic_energy=float(data["kinetic_energy"][-1]),
        )
    except drape.UnstableError as e:
        row.update(stable=False, failure=str(e))
    except drape.SceneError as e:
        row.update(stable=False, failure=f"bad scene key: {e}")
    row["wall_seconds"] = time.perf_counter() - started
    row["file"] = f"{name}.npz" if out and row["stable"] else None
    return row


def sweep(
    grid: Dict[str, Sequence[Any]],
    scene: Optional[drape.Scene] = None,
    duration: float = 2.0,
    fps: float = 30.0,
    out: Optional[str] = None,
    address: Optional[str] = None,
    sequential: bool = False,
) -> List[Dict[str, Any]]:
    """Runs every combination of `grid` as a Ray task (or one after another with `sequential`)
    and returns one result row per run, in the grid's order."""
    scene = scene or drape.Scene.default()
    text = scene.to_toml()
    runs = combinations(grid)
    names = [f"run_{i:04d}" for i in range(len(runs))]
    if out:
        os.makedirs(out, exist_ok=True)
    if sequential:
        return [simulate(text, keys, duration, fps, out, name) for keys, name in zip(runs, names)]
    import ray

    if not ray.is_initialized():
        # No runtime_env: the tasks then run in the workers Ray starts with the cluster,
        # rather than in new ones started for an environment of their own.
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    if __name__ != "__main__":
        # Imported as a module (a notebook, a test): ship this module's code to the workers by
        # value, since they cannot import it from where it was imported.
        ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    task = ray.remote(num_cpus=1)(simulate)
    return ray.get([task.remote(text, keys, duration, fps, out, name, True) for keys, name in zip(runs, names)])


def table(rows: Iterable[Dict[str, Any]]) -> str:
    """A plain-text table of result rows."""
    rows = list(rows)
    columns = list(dict.fromkeys(k for row in rows for k in row if k != "failure"))

    def cell(value: Any) -> str:
        return f"{value:.4g}" if isinstance(value, float) else str(value)

    cells = [[cell(row.get(c, "")) for c in columns] for row in rows]
    widths = [max(len(c), *(len(r[i]) for r in cells)) for i, c in enumerate(columns)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(columns, widths))]
    lines += ["  ".join(v.ljust(w) for v, w in zip(r, widths)) for r in cells]
    lines += [f"{row['failure']}" for row in rows if row.get("failure")]
    return "\n".join(lines)


def parse_param(text: str) -> tuple:
    """KEY=V1,V2,... with each value JSON (numbers, true/false, [lists]) or a bare string."""
    key, _, values = text.partition("=")
    if not key or not values:
        raise argparse.ArgumentTypeError(f"expected KEY=V1,V2,..., got {text!r}")
    try:
        parsed = json.loads(f"[{values}]")
    except json.JSONDecodeError:
        parsed = values.split(",")
    return key, parsed


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", help="scene file to start from (default: the built-in default scene)")
    parser.add_argument("--param", action="append", type=parse_param, default=[], metavar="KEY=V1,V2", help="a scene key and its values (repeat for more keys)")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds per run")
    parser.add_argument("--fps", type=float, default=30.0, help="frames per simulated second")
    parser.add_argument("--out", help="folder for the .npz datasets and results.json")
    parser.add_argument("--address", help="Ray cluster address (default: start a local one)")
    parser.add_argument("--sequential", action="store_true", help="run one after another without Ray")
    args = parser.parse_args(argv)
    grid = dict(args.param) or DEFAULT_GRID
    scene = drape.Scene.load(args.scene) if args.scene else None
    started = time.perf_counter()
    rows = sweep(grid, scene, args.duration, args.fps, args.out, args.address, args.sequential)
    print(table(rows))
    print(f"{len(rows)} runs in {time.perf_counter() - started:.1f} s")
    if args.out:
        with open(os.path.join(args.out, "results.json"), "w") as f:
            json.dump(rows, f, indent=2)
    return 0 if all(row["stable"] for row in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
