"""drape.run: the same frames and files as `drape run`, bit for bit."""

import json

import numpy as np
import pytest

import drape
from conftest import run_cli


def read_ply_positions(path):
    """Vertex x, y, z of a binary little-endian PLY written by `drape run --format ply`."""
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode()
    count = int(next(line.split()[2] for line in header.splitlines() if line.startswith("element vertex")))
    names = [line.split()[2] for line in header.split("element vertex")[1].split("element")[0].splitlines() if line.startswith("property")]
    assert "binary_little_endian" in header and names[:3] == ["x", "y", "z"]
    row = np.dtype([(n, "<f4") for n in names])
    vertices = np.frombuffer(data, dtype=row, count=count, offset=end)
    return np.stack([vertices[n] for n in ("x", "y", "z")], axis=1)


@pytest.mark.parametrize("integrator", ["xpbd", "backward-euler"])
def test_frames_equal_the_command_lines_bit_for_bit(tmp_path, cli, integrator):
    scene = drape.Scene.default()
    scene.set("cloth.resolution", [12, 12])
    scene.set("solver.integrator", integrator)
    scene.set("wind.enabled", True)
    path = tmp_path / "scene.toml"
    scene.save(path)
    out = tmp_path / "cli"
    done = run_cli(cli, "run", str(path), "--duration", "0.5", "--fps", "30", "--out", str(out), "--format", "ply", "--quiet")
    assert done.returncode == 0, done.stderr
    frames = drape.run(scene, 0.5, 30)
    assert frames.shape == (16, 144, 3)
    for k in (0, 7, 15):
        assert np.array_equal(frames[k], read_ply_positions(out / f"frame_{k:05d}.ply")), f"frame {k}"
    stepped = scene.simulation().run(0.5, 30)
    assert np.array_equal(stepped, frames)


def test_run_with_out_writes_what_the_cli_writes(tmp_path, cli, repo):
    scene_path = repo / "scenes" / "rope.toml"
    mine, theirs = tmp_path / "py", tmp_path / "cli"
    summary = drape.run(scene_path, 0.25, 20, out=mine, formats=["obj", "ply", "gltf"], summary=tmp_path / "py.json")
    done = run_cli(cli, "run", str(scene_path), "--duration", "0.25", "--fps", "20", "--out", str(theirs), "--format", "obj,ply,gltf", "--summary", str(tmp_path / "cli.json"), "--quiet")
    assert done.returncode == 0, done.stderr
    names = sorted(p.name for p in mine.iterdir())
    assert names == sorted(p.name for p in theirs.iterdir())
    assert "animation.glb" in names and "frame_00005.obj" in names
    for name in names:
        assert (mine / name).read_bytes() == (theirs / name).read_bytes(), name
    cli_summary = json.loads((tmp_path / "cli.json").read_text())
    assert summary == json.loads((tmp_path / "py.json").read_text())
    timing = {"wall_seconds", "total_seconds"}
    assert {k: v for k, v in summary.items() if k not in timing} == {k: v for k, v in cli_summary.items() if k not in timing}
    assert summary["stable"] is True and summary["frames"] == 6


def test_run_refuses_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="unknown export format"):
        drape.run(drape.Scene.default(), 0.1, 10, out=tmp_path, formats=["stl"])
    with pytest.raises(ValueError, match="needs `out`"):
        drape.run(drape.Scene.default(), 0.1, 10, formats=["ply"])
    with pytest.raises(ValueError, match="`fps`"):
        drape.run(drape.Scene.default(), 0.1, 0)
    with pytest.raises(TypeError, match="drape.Scene or the path"):
        drape.run(42)
    with pytest.raises(drape.SceneError, match="cannot read scene file"):
        drape.run(tmp_path / "nope.toml")


def test_an_unstable_run_raises_after_writing_its_frames(tmp_path):
    scene = drape.Scene.default()
    scene.set("cloth.resolution", [6, 6])
    scene.set("cloth.pin", "none")
    scene.set("solver.max_speed", 0.5)
    with pytest.raises(drape.UnstableError) as caught:
        drape.run(scene, 1.0, 60, out=tmp_path)
    assert caught.value.summary["stable"] is False
    assert caught.value.summary["failure"]["step"] == caught.value.step
    assert (tmp_path / "frame_00000.obj").exists()
