"""Runs as datasets for learned simulators: one ``.npz`` per run, in MeshGraphNets' layout.

Fields (n particles, m triangles, k springs, F frames including frame 0):

==================  ==============  =====================================================
``mesh_pos``        (n, 2) float32  rest-space 2D coordinates, m: the texture coordinates
                                    scaled so that structural springs keep their rest
                                    length on average (MeshGraphNets' ``mesh_pos``)
``world_pos``       (F, n, 3) f32   positions per frame, m (``world_pos``)
``cells``           (m, 3) int32    triangles, counter-clockwise (``cells``)
``node_type``       (n,) int32      0 free (NORMAL), 3 pinned (HANDLE), as in MeshGraphNets
``pinned``          (n,) bool       the pinned particles
``rest_pos``        (n, 3) float32  positions as built, m
``uv``              (n, 2) float32  texture coordinates
``springs``         (k, 2) int32    spring end points; ``spring_kind`` (k,) uint8: 0
                                    structural, 1 shear, 2 bending
``mass``            (n,) float32    particle masses, kg
``time``            (F,) float64    simulated time of each frame, s
``kinetic_energy``, ``gravitational_energy``, ``elastic_energy``, ``total_energy``
                    (F,) float64    J, per frame
``max_stretch``     (F,) float32    largest structural stretch l / L0 - 1
``min_height``      (F,) float32    lowest particle, m
``center_of_mass``  (F, 3) float32  m
``fps``, ``dt``     () float64      frames per second; the physics step actually used, s
``scene_toml``      () str          the full scene, as TOML (``drape.Scene.from_toml``)
==================  ==============  =====================================================

The same fields go to Parquet (:func:`save_parquet`, with ``pyarrow``) as **one row per run**
with a column per field (arrays as nested lists, their last axis a fixed-size list), so the
files of a sweep concatenate into one table; :func:`load_parquet` gives back one dict per row.
"""

from __future__ import annotations

import os
import tempfile
from typing import Any, Dict, List, Union

import numpy as np

from ._drape import Scene

NODE_TYPE_NORMAL = 0
"""``node_type`` of a free particle (MeshGraphNets' NodeType.NORMAL)."""
NODE_TYPE_HANDLE = 3
"""``node_type`` of a pinned particle (MeshGraphNets' NodeType.HANDLE)."""

PathLike = Union[str, "os.PathLike[str]"]


def _scene(scene: Union[Scene, PathLike]) -> Scene:
    return scene if isinstance(scene, Scene) else Scene.load(scene)


def _mesh_pos(uv: np.ndarray, rest: np.ndarray, springs: np.ndarray, kinds: np.ndarray) -> np.ndarray:
    structural = springs[kinds == 0]
    if len(structural) == 0:
        return uv.astype(np.float32)
    a, b = structural[:, 0], structural[:, 1]
    in_uv = np.linalg.norm(uv[a] - uv[b], axis=1)
    in_space = np.linalg.norm(rest[a] - rest[b], axis=1)
    used = in_uv > 0
    scale = float(in_space[used].sum() / in_uv[used].sum()) if used.any() else 1.0
    return (uv * scale).astype(np.float32)


def dataset(scene: Union[Scene, PathLike], duration: float = 2.0, fps: float = 60.0) -> Dict[str, Any]:
    """Simulates ``scene`` for ``duration`` s at ``fps`` and returns the dataset's fields (see
    the module's documentation) as a dict of NumPy arrays. Raises ``drape.UnstableError`` if
    the run fails."""
    scene = _scene(scene)
    sim = scene.simulation()
    recorded = sim.record_frames(duration, fps)
    frames = len(recorded["time"])
    uv, rest, springs, kinds = sim.uv, sim.rest_positions, sim.springs, sim.spring_kinds
    pinned = sim.pinned
    steps_per_frame = sim.steps / max(frames - 1, 1)
    data: Dict[str, Any] = {
        "mesh_pos": _mesh_pos(uv, rest, springs, kinds),
        "world_pos": recorded.pop("world_pos"),
        "cells": sim.triangles.astype(np.int32),
        "node_type": np.where(pinned, NODE_TYPE_HANDLE, NODE_TYPE_NORMAL).astype(np.int32),
        "pinned": pinned,
        "rest_pos": rest,
        "uv": uv,
        "springs": springs.astype(np.int32),
        "spring_kind": kinds,
        "mass": sim.masses,
        "fps": np.float64(fps),
        "dt": np.float64(1.0 / fps / steps_per_frame) if frames > 1 else np.float64(scene.dt),
        "scene_toml": np.array(scene.to_toml()),
    }
    data.update(recorded)
    return data


def save_npz(path: PathLike, scene: Union[Scene, PathLike], duration: float = 2.0, fps: float = 60.0) -> Dict[str, Any]:
    """Simulates ``scene`` and writes its dataset to ``path`` (compressed ``.npz``), whole or not
    at all: the file appears only once completely written. Returns the fields."""
    data = dataset(scene, duration, fps)
    write_npz(path, data)
    return data


def _write_whole(path: PathLike, kind: str, write) -> None:
    """Calls ``write(temp)`` on a temporary file beside ``path``, then renames it into place:
    ``path`` is never half-written, and a failed write leaves nothing behind."""
    path = os.fspath(path)
    fd, temp = tempfile.mkstemp(prefix=".drape-", suffix=kind + ".tmp", dir=os.path.dirname(os.path.abspath(path)))
    os.close(fd)
    try:
        write(temp)
        os.replace(temp, path)
    except BaseException:
        if os.path.exists(temp):
            os.unlink(temp)
        raise


def write_npz(path: PathLike, data: Dict[str, Any]) -> None:
    """Writes ``data`` to ``path`` as a compressed ``.npz`` through a temporary file beside it."""
    def save(temp: str) -> None:
        # A file object: given a name, NumPy would append ".npz" to the temporary name.
        with open(temp, "wb") as f:
            np.savez_compressed(f, **data)

    _write_whole(path, ".npz", save)


def _pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("Parquet needs pyarrow: pip install pyarrow (or pip install 'drape[parquet]')") from e
    return pyarrow


def _nested(pa, value: np.ndarray):
    """One Arrow element holding `value`: nested lists, the last axis a fixed-size list."""
    flat = pa.array(value.reshape(-1), type=pa.from_numpy_dtype(value.dtype))
    dims = value.shape
    if value.ndim >= 2:
        flat = pa.FixedSizeListArray.from_arrays(flat, value.shape[-1])
        dims = value.shape[:-1]
    for axis in range(len(dims) - 1, -1, -1):
        outer = int(np.prod(dims[:axis]))
        flat = pa.ListArray.from_arrays(pa.array(np.arange(outer + 1, dtype=np.int32) * dims[axis]), flat)
    return flat


def _array(pa, values) -> np.ndarray:
    """The NumPy array of one row's Arrow values (the inverse of `_nested`)."""
    if pa.types.is_fixed_size_list(values.type):
        return _array(pa, values.flatten()).reshape(len(values), values.type.list_size)
    if pa.types.is_list(values.type):
        inner = _array(pa, values.flatten())
        return inner.reshape(len(values), -1, *inner.shape[1:])
    return values.to_numpy(zero_copy_only=False)


def to_arrow(data: Dict[str, Any]):
    """The dataset `data` as a one-row ``pyarrow.Table``."""
    pa = _pyarrow()
    columns = {}
    for key, value in data.items():
        value = np.asarray(value)
        columns[key] = pa.array([value.item()]) if value.ndim == 0 else _nested(pa, value)
    return pa.table(columns)


def save_parquet(path: PathLike, scene: Union[Scene, PathLike], duration: float = 2.0, fps: float = 60.0) -> Dict[str, Any]:
    """Simulates ``scene`` and writes its dataset to ``path`` as a one-row Parquet file, whole
    or not at all. Returns the fields."""
    data = dataset(scene, duration, fps)
    write_parquet(path, data)
    return data


def write_parquet(path: PathLike, data: Dict[str, Any]) -> None:
    """Writes ``data`` to ``path`` as a one-row Parquet file through a temporary file beside it."""
    pa = _pyarrow()
    table = to_arrow(data)
    _write_whole(path, ".parquet", lambda temp: pa.parquet.write_table(table, temp))


def load_parquet(path: PathLike) -> List[Dict[str, Any]]:
    """Reads Parquet datasets (one file, or a folder of them as one table): one dict of NumPy
    arrays per run, as :func:`load_npz` gives (``scene_toml`` a str)."""
    pa = _pyarrow()
    table = pa.parquet.read_table(os.fspath(path))
    runs = []
    for row in range(table.num_rows):
        run: Dict[str, Any] = {}
        for name in table.column_names:
            column = table.column(name).combine_chunks()
            if pa.types.is_list(column.type):
                run[name] = _array(pa, column[row].values)
            else:
                item = column[row].as_py()
                run[name] = item if isinstance(item, str) else np.asarray(item, dtype=column.type.to_pandas_dtype())
        runs.append(run)
    return runs


def load_npz(path: PathLike) -> Dict[str, Any]:
    """Reads a dataset written by :func:`save_npz` into a dict (``scene_toml`` as a str)."""
    with np.load(os.fspath(path), allow_pickle=False) as f:
        data = {k: f[k] for k in f.files}
    data["scene_toml"] = str(data["scene_toml"])
    return data
