"""The Ray sweep example: a small sweep (4 tasks) on a local Ray instance."""

import sys

import numpy as np
import pytest

import drape

ray = pytest.importorskip("ray", reason="the sweep needs ray: pip install 'ray>=2.9'")


@pytest.fixture(scope="module")
def sweep_module(repo):
    sys.path.insert(0, str(repo / "examples"))
    import sweep

    yield sweep
    sys.path.remove(str(repo / "examples"))


def test_a_four_task_sweep_on_local_ray_writes_datasets_equal_to_local_runs(sweep_module, tmp_path):
    grid = {"springs.bending.stiffness": [50.0, 500.0], "wind.speed": [0.0, 6.0]}
    scene = drape.Scene.default()  # has air, so the wind acts
    scene.set("cloth.resolution", [10, 10])
    try:
        rows = sweep_module.sweep(grid, scene, duration=0.5, fps=20, out=str(tmp_path))
    finally:
        ray.shutdown()
    assert [(r["springs.bending.stiffness"], r["wind.speed"]) for r in rows] == [(50.0, 0.0), (50.0, 6.0), (500.0, 0.0), (500.0, 6.0)]
    assert all(r["stable"] for r in rows), sweep_module.table(rows)
    for row in rows:
        data = drape.load_npz(tmp_path / row["file"])
        expected = scene.copy()
        expected.set("springs.bending.stiffness", row["springs.bending.stiffness"])
        expected.set("wind.speed", row["wind.speed"])
        expected.set("wind.enabled", True)
        assert np.array_equal(data["world_pos"], drape.run(expected, 0.5, 20))
    # The runs differ from one another: the parameters reached the workers.
    finals = [drape.load_npz(tmp_path / r["file"])["world_pos"][-1] for r in rows]
    assert all(not np.array_equal(finals[0], f) for f in finals[1:])
    text = sweep_module.table(rows)
    assert "wind.speed" in text and len(text.splitlines()) == 5


def test_parameters_parse_from_the_command_line(sweep_module):
    assert sweep_module.parse_param("wind.speed=0,4.5") == ("wind.speed", [0, 4.5])
    assert sweep_module.parse_param("cloth.resolution=[8,8],[16,16]") == ("cloth.resolution", [[8, 8], [16, 16]])
    assert sweep_module.parse_param("solver.integrator=xpbd,bdf2") == ("solver.integrator", ["xpbd", "bdf2"])
    assert len(sweep_module.combinations(sweep_module.DEFAULT_GRID)) == 8
