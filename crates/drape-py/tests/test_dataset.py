"""Datasets: one .npz per run in MeshGraphNets' layout, equal to the run's frames."""

import numpy as np
import pytest

import drape


def scene():
    s = drape.Scene.default()
    s.set("cloth.resolution", [10, 8])
    return s


def test_npz_fields_shapes_and_values(tmp_path):
    s = scene()
    path = tmp_path / "run.npz"
    drape.save_npz(path, s, duration=0.5, fps=20)
    data = drape.load_npz(path)
    n, frames = 80, 11
    assert data["world_pos"].shape == (frames, n, 3) and data["world_pos"].dtype == np.float32
    assert data["mesh_pos"].shape == (n, 2) and data["mesh_pos"].dtype == np.float32
    assert data["cells"].shape == (2 * 9 * 7, 3) and data["cells"].dtype == np.int32
    assert data["node_type"].dtype == np.int32
    assert set(np.unique(data["node_type"])) == {drape.NODE_TYPE_NORMAL, drape.NODE_TYPE_HANDLE}
    assert np.array_equal(data["node_type"] == drape.NODE_TYPE_HANDLE, data["pinned"])
    for key in ("time", "kinetic_energy", "gravitational_energy", "elastic_energy", "total_energy", "max_stretch", "min_height"):
        assert data[key].shape == (frames,), key
    assert data["center_of_mass"].shape == (frames, 3)
    assert np.allclose(data["time"], np.arange(frames) / 20, atol=1e-6)
    assert np.array_equal(data["world_pos"], drape.run(s, 0.5, 20))
    assert np.array_equal(data["world_pos"][0], data["rest_pos"])
    assert drape.Scene.from_toml(data["scene_toml"]) == s
    assert float(data["fps"]) == 20.0 and float(data["dt"]) * 20 * round(1 / 20 / float(data["dt"])) == pytest.approx(1.0)


def test_mesh_pos_keeps_rest_lengths():
    data = drape.dataset(scene(), duration=0.05, fps=20)
    kinds = data["spring_kind"]
    a, b = data["springs"][kinds == 0].T
    in_2d = np.linalg.norm(data["mesh_pos"][a] - data["mesh_pos"][b], axis=1)
    in_3d = np.linalg.norm(data["rest_pos"][a] - data["rest_pos"][b], axis=1)
    assert np.allclose(in_2d, in_3d, rtol=1e-4)


def test_centre_of_mass_and_energy_match_the_frames():
    data = drape.dataset(scene(), duration=0.3, fps=30)
    mass = data["mass"].astype(np.float64)
    centre = (data["world_pos"].astype(np.float64) * mass[None, :, None]).sum(axis=1) / mass.sum()
    assert np.allclose(data["center_of_mass"], centre, atol=1e-5)
    assert np.allclose(data["total_energy"], data["kinetic_energy"] + data["gravitational_energy"] + data["elastic_energy"])


def test_a_failed_write_leaves_no_file(tmp_path):
    target = tmp_path / "missing-folder" / "run.npz"
    with pytest.raises(OSError):
        drape.save_npz(target, scene(), duration=0.05, fps=20)
    assert not target.exists()
    from drape.dataset import write_npz

    with pytest.raises(ValueError):
        write_npz(tmp_path / "bad.npz", {"world_pos": np.zeros(3), "ragged": [[1.0], [1.0, 2.0]]})
    assert list(tmp_path.iterdir()) == []


def test_parquet_holds_one_run_per_row_equal_to_the_npz(tmp_path):
    pytest.importorskip("pyarrow", reason="Parquet needs pyarrow")
    s = scene()
    data = drape.save_parquet(tmp_path / "a.parquet", s, duration=0.3, fps=20)
    other = scene()
    other.set("wind.enabled", True)
    drape.save_parquet(tmp_path / "b.parquet", other, duration=0.3, fps=20)
    [alone] = drape.load_parquet(tmp_path / "a.parquet")
    assert set(alone) == set(data)
    for key, value in data.items():
        if key == "scene_toml":
            assert alone[key] == str(value)
        else:
            expected = np.asarray(value)
            assert alone[key].shape == expected.shape and alone[key].dtype == expected.dtype, key
            assert np.array_equal(alone[key], expected), key
    both = drape.load_parquet(tmp_path)  # the folder as one table: a sweep's files together
    assert len(both) == 2
    assert {r["world_pos"].shape for r in both} == {data["world_pos"].shape}
    assert not np.array_equal(both[0]["world_pos"], both[1]["world_pos"])
    assert drape.to_arrow(data).num_rows == 1
