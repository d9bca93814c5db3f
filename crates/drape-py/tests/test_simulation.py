"""drape.Simulation: arrays, stepping, controls, failures, the GIL."""

import threading
import time

import numpy as np
import pytest

import drape


def small(n=12, **keys):
    scene = drape.Scene.default()
    scene.set("cloth.resolution", [n, n])
    for key, value in keys.items():
        scene.set(key.replace("__", "."), value)
    return scene


def test_state_arrays_have_documented_shapes_and_dtypes():
    sim = small(12).simulation()
    n = 144
    for name in ("positions", "velocities", "normals", "rest_positions"):
        array = getattr(sim, name)
        assert array.shape == (n, 3) and array.dtype == np.float32, name
    assert sim.uv.shape == (n, 2) and sim.uv.dtype == np.float32
    assert sim.triangles.shape == (2 * 11 * 11, 3) and sim.triangles.dtype == np.uint32
    assert sim.springs.shape[1] == 2 and sim.springs.dtype == np.uint32
    assert sim.spring_kinds.shape == (len(sim.springs),) and set(np.unique(sim.spring_kinds)) == {0, 1, 2}
    assert sim.masses.shape == (n,) and sim.masses.sum() == pytest.approx(sim.get("cloth.mass") or 0.2, rel=1e-5)
    assert sim.pinned.dtype == np.bool_ and sim.pinned.sum() == len(sim.pin_indices) > 0
    assert np.array_equal(np.flatnonzero(sim.pinned), np.sort(sim.pin_indices))
    assert sim.triangles.max() < n and sim.springs.max() < n
    assert np.allclose(np.linalg.norm(sim.normals, axis=1), 1.0, atol=1e-5)


def test_arrays_are_copies():
    sim = small(8).simulation()
    before = sim.positions
    kept = before.copy()
    before[:] = 99.0
    assert np.array_equal(sim.positions, kept)
    sim.step()
    assert np.array_equal(before, np.full_like(before, 99.0))


def test_step_and_run_advance_time_and_frames_match_steps():
    sim = small(8).simulation()
    stats = sim.step(1 / 240)
    assert set(stats) == {"substeps", "iterations", "residual", "measured", "linear_iterations", "raised", "retaken"}
    assert sim.steps == 1 and sim.time == pytest.approx(1 / 240)
    start = sim.positions
    frames = sim.run(0.25, fps=40)
    assert frames.shape == (11, 64, 3) and frames.dtype == np.float32
    assert np.array_equal(frames[0], start)
    assert np.array_equal(frames[-1], sim.positions)
    assert sim.time == pytest.approx(1 / 240 + 0.25, rel=1e-6)
    with pytest.raises(ValueError, match="`seconds`"):
        sim.run(-1.0)
    with pytest.raises(ValueError, match="time step"):
        sim.step(0.0)


def test_reset_restores_the_initial_state():
    sim = small(8).simulation()
    start = sim.positions
    sim.run(0.2)
    assert not np.array_equal(sim.positions, start)
    sim.reset()
    assert np.array_equal(sim.positions, start) and sim.time == 0.0 and sim.steps == 0


def test_pins_follow_translate_rotate_and_assigned_targets():
    sim = small(8, solver__integrator="xpbd").simulation()
    pins = sim.pin_indices
    start = sim.positions[pins]
    sim.translate_pins([0.1, 0.0, 0.0])
    sim.step()
    assert np.allclose(sim.positions[pins], start + [0.1, 0.0, 0.0], atol=1e-6)
    targets = sim.pin_targets
    targets[:, 1] -= 0.05
    sim.pin_targets = targets
    sim.step()
    assert np.allclose(sim.positions[pins], targets, atol=1e-6)
    centre = targets.mean(axis=0)
    sim.rotate_pins(0.2)
    sim.step()
    before, after = (targets - centre)[:, [0, 2]], (sim.positions[pins] - centre)[:, [0, 2]]
    assert np.allclose(np.linalg.norm(after, axis=1), np.linalg.norm(before, axis=1), atol=1e-5)
    turned = np.arctan2(before[:, 0] * after[:, 1] - before[:, 1] * after[:, 0], (before * after).sum(axis=1))
    assert np.allclose(np.abs(turned), 0.2, atol=1e-5)
    with pytest.raises(ValueError, match=r"expected 8 rows \(one per pinned particle\), got 3"):
        sim.pin_targets = np.zeros((3, 3))
    with pytest.raises(ValueError, match="finite"):
        sim.translate_pins([np.nan, 0, 0])


def test_pin_modes_and_drop():
    sim = small(8).simulation()
    sim.set("cloth.pin", "upper-edge")
    assert sim.pinned.sum() == 8
    sim.set("cloth.pin", [0, 5, 9])
    assert sorted(sim.pin_indices.tolist()) == [0, 5, 9]
    with pytest.raises(drape.SceneError, match="cloth.pin"):
        sim.set("cloth.pin", "sideways")
    sim.drop_cloth()
    assert sim.pinned.sum() == 0
    fall = sim.run(0.2)
    assert fall[-1][:, 1].mean() < fall[0][:, 1].mean() - 0.1


def test_grab_pulls_a_particle_towards_its_target():
    sim = small(10, solver__integrator="xpbd").simulation()
    corner = 99  # bottom row, far from the pins
    sim.grab_particle(corner)
    assert sim.grabbed == corner
    target = sim.positions[corner] + [0.0, 0.0, 0.5]
    sim.move_grab(target)
    sim.run(0.5)
    assert sim.positions[corner][2] > 0.2
    sim.release()
    assert sim.grabbed is None
    with pytest.raises(ValueError, match="pinned"):
        sim.grab_particle(int(sim.pin_indices[0]))
    with pytest.raises(ValueError, match="below the particle count"):
        sim.grab_particle(10_000)
    hit = sim.grab(sim.positions[55] + [0.0, 0.0, 2.0], [0.0, 0.0, -1.0])
    assert hit is not None and not sim.pinned[hit]
    assert sim.grab([0.0, 50.0, 5.0], [0.0, 0.0, -1.0]) is None


def test_live_keys_change_the_running_cloth():
    calm = small(10).simulation()
    windy = small(10).simulation()
    windy.set("wind.enabled", True)
    windy.set("wind.speed", 10.0)
    assert windy.get("wind.speed") == 10.0
    calm.run(0.5)
    windy.run(0.5)
    shift = np.abs(windy.positions - calm.positions).max()
    assert shift > 0.02
    windy.integrator = "xpbd"
    assert windy.integrator == "xpbd" and windy.scene.get("solver.integrator") == "xpbd"
    with pytest.raises(ValueError, match="set it on the Scene"):
        windy.set("cloth.resolution", [4, 4])
    with pytest.raises(drape.SceneError, match="wind.speed"):
        windy.set("wind.speed", -3.0)


def test_colliders_move_and_bad_indices_are_refused(repo):
    scene = drape.Scene.load(repo / "scenes" / "table.toml")
    scene.set("cloth.resolution", [8, 8])
    sim = scene.simulation()
    start = scene.get("collider[0].position")
    sim.move_collider(0, [0.0, 0.01, 0.0])
    sim.step()
    moved = sim.scene.get("collider[0].position")
    assert moved[1] == pytest.approx(start[1] + 0.01, abs=1e-6)
    with pytest.raises(ValueError, match="colliders"):
        sim.move_collider(5, [0.0, 0.0, 0.0])


def test_diagnostics_report_energies_and_centre():
    sim = small(8).simulation()
    d = sim.diagnostics()
    for key in ("kinetic_energy", "gravitational_energy", "elastic_energy", "total_energy", "max_stretch", "min_height"):
        assert np.isfinite(d[key]), key
    assert d["total_energy"] == pytest.approx(d["kinetic_energy"] + d["gravitational_energy"] + d["elastic_energy"])
    assert np.allclose(d["center_of_mass"], sim.positions.astype(np.float64).mean(axis=0), atol=1e-5)


def test_an_unstable_step_raises_with_time_step_particle_and_keeps_the_state():
    sim = small(8, cloth__pin="none", solver__max_speed=0.5).simulation()
    with pytest.raises(drape.UnstableError) as caught:
        sim.run(2.0)
    e = caught.value
    assert e.kind == "runaway" and 0 <= e.particle < 64 and e.spring is None
    assert e.step == sim.steps and e.time == pytest.approx(sim.time)
    assert f"step {e.step}" in str(e) and f"particle {e.particle}" in str(e)
    assert e.frames.shape[1:] == (64, 3)
    kept = sim.positions
    assert np.isfinite(kept).all() and np.abs(sim.velocities).max() <= 0.5
    with pytest.raises(drape.UnstableError):
        sim.step()
    assert np.array_equal(sim.positions, kept) and sim.failure == str(e)
    sim.reset()
    sim.step()


def test_stepping_releases_the_gil():
    sim = small(48, solver__integrator="backward-euler").simulation()
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    thread = threading.Thread(target=count)
    started = time.perf_counter()
    thread.start()
    time.sleep(0.01)
    before = len(ticks)
    sim.run(0.5)
    during = len(ticks) - before
    elapsed = time.perf_counter() - started
    stop.set()
    thread.join()
    # With the GIL held the other thread would not tick at all during the run.
    assert elapsed > 0.1, "the run is too short to tell"
    assert during >= 10, f"the Python thread ticked {during} times during a {elapsed:.2f} s run"


def test_threads_can_be_set_only_before_the_first_step():
    with pytest.raises(ValueError, match="between 1 and 1024"):
        drape.set_threads(0)
    small(48).simulation().step()  # large enough to start the thread pool
    with pytest.raises(RuntimeError, match="before the first step"):
        drape.set_threads(1)
