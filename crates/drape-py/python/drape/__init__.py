"""Drape: real-time cloth simulation from Python.

The same scenes, physics and exports as the ``drape`` command line, with the state as NumPy
arrays::

    import drape
    scene = drape.Scene.default()
    scene.set("cloth.resolution", [64, 64])
    sim = scene.simulation()
    frames = sim.run(2.0, fps=60)          # (121, n, 3) float32
    drape.run(scene, 2.0, 60, out="frames", formats=["ply"])
    drape.save_npz("run.npz", scene, 2.0, 60)   # a MeshGraphNets-style dataset (or save_parquet)

Exceptions: :class:`SceneError` (a wrong scene: file, line, key and allowed range) and
:class:`UnstableError` (a step that blew up; the state before it is kept).
"""

from ._drape import (
    FORMATS,
    INTEGRATORS,
    Scene,
    SceneError,
    Simulation,
    UnstableError,
    __version__,
    run,
    set_threads,
)
from .dataset import NODE_TYPE_HANDLE, NODE_TYPE_NORMAL, dataset, load_npz, load_parquet, save_npz, save_parquet, to_arrow

__all__ = [
    "FORMATS",
    "INTEGRATORS",
    "NODE_TYPE_HANDLE",
    "NODE_TYPE_NORMAL",
    "Scene",
    "SceneError",
    "Simulation",
    "UnstableError",
    "__version__",
    "dataset",
    "load_npz",
    "load_parquet",
    "run",
    "save_npz",
    "save_parquet",
    "set_threads",
    "to_arrow",
]
