"""drape.Scene: loading, keys, validation errors like the command line's, pickling."""

import copy
import pickle

import pytest

import drape
from conftest import run_cli


def test_built_in_scenes_load_and_name_themselves():
    assert drape.Scene.default().origin == "<built-in>"
    assert drape.Scene.bench().name
    assert "cloth" in drape.Scene.default().to_toml()


def test_load_reads_a_file_and_from_toml_reads_text(repo):
    path = repo / "scenes" / "default.toml"
    loaded = drape.Scene.load(path)
    assert loaded.origin == str(path)
    assert loaded == drape.Scene.from_toml(path.read_text())
    assert loaded == drape.Scene.load(str(path))


def test_set_and_get_any_key():
    scene = drape.Scene.default()
    scene.set("cloth.resolution", [20, 12])
    assert scene.get("cloth.resolution") == [20, 12]
    scene["springs.bending.stiffness"] = 2.5
    assert scene["springs.bending.stiffness"] == 2.5
    scene.set("wind.enabled", True)
    assert scene.get("wind.enabled") is True
    scene.set("solver.integrator", "xpbd")
    assert scene.simulation().integrator == "xpbd"
    assert scene.simulation().particle_count == 20 * 12


def test_numpy_values_are_accepted():
    np = pytest.importorskip("numpy")
    scene = drape.Scene.default()
    scene.set("cloth.resolution", np.array([10, 11]))
    scene.set("cloth.mass", np.float32(0.25))
    scene.set("wind.enabled", np.bool_(True))
    assert scene.get("cloth.resolution") == [10, 11]
    assert scene.get("cloth.mass") == pytest.approx(0.25)
    assert scene.get("wind.enabled") is True


def test_a_bad_value_names_the_key_and_range_and_leaves_the_scene_unchanged():
    scene = drape.Scene.default()
    before = scene.to_toml()
    with pytest.raises(drape.SceneError) as caught:
        scene.set("cloth.mass", -1.0)
    message = str(caught.value)
    assert "`cloth.mass`" in message and "must be greater than 0 and at most" in message
    assert caught.value.errors[0]["key"] == "cloth.mass"
    assert scene.to_toml() == before
    with pytest.raises(drape.SceneError, match="unknown field `colour`"):
        scene.set("cloth.colour", 1)
    with pytest.raises(drape.SceneError, match="applies only to shape"):
        scene.set("cloth.segments", 10)
    with pytest.raises(TypeError, match="cloth.mass"):
        scene.set("cloth.mass", object())
    assert isinstance(caught.value, ValueError)


def test_file_errors_are_the_command_lines_message(tmp_path, cli):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n[cloth]\nresolution = [1, 40]\nmass = 99999.0\n')
    with pytest.raises(drape.SceneError) as caught:
        drape.Scene.load(bad)
    errors = caught.value.errors
    assert {e["key"] for e in errors} == {"cloth.resolution", "cloth.mass"}
    assert all(e["file"] == str(bad) and e["line"] in (3, 4) for e in errors)
    checked = run_cli(cli, "check", str(bad))
    assert checked.returncode != 0
    for line in str(caught.value).splitlines():
        assert line in checked.stdout + checked.stderr


def test_missing_file_and_syntax_error_are_scene_errors(tmp_path):
    with pytest.raises(drape.SceneError, match="cannot read scene file"):
        drape.Scene.load(tmp_path / "missing.toml")
    with pytest.raises(drape.SceneError, match=r"x\.toml:1"):
        drape.Scene.from_toml("name = ", origin="x.toml")


def test_pickle_copy_and_save_round_trip(tmp_path):
    scene = drape.Scene.default()
    scene.set("cloth.resolution", [9, 7])
    assert pickle.loads(pickle.dumps(scene)) == scene
    assert copy.deepcopy(scene) == scene
    other = scene.copy()
    other.set("cloth.mass", 0.3)
    assert other != scene
    path = tmp_path / "saved.toml"
    scene.save(path)
    assert drape.Scene.load(path) == scene
