"""Scenes, episodes, the simulator and its NumPy arrays."""

import math

import numpy as np
import pytest

import rememnav


def test_generate_is_deterministic_and_saves_and_loads(tmp_path):
    a = rememnav.Scene.generate(seed=7, rooms=4)
    b = rememnav.Scene.generate(seed=7, rooms=4)
    assert a.seed == 7 and a.voxel_size_m == 0.05
    assert a.objects == b.objects and len(a.rooms) == 4
    path = tmp_path / "house.rvox"
    a.save(path)
    loaded = rememnav.Scene.load(str(path))
    assert loaded.objects == a.objects and loaded.rooms == a.rooms and loaded.name == a.name


def test_builtin_episodes_of_one_house(episodes, tmp_path):
    assert len(episodes) == 50
    assert episodes.scene_ids == ["builtin-01"]
    first, last = episodes[0], episodes[-1]
    assert first.episode_id == "builtin-01-000" and last.episode_id == "builtin-01-049"
    assert first.geodesic_distance_m > 0 and first.goals
    assert first.goals[0]["object_category"] == first.object_category
    with pytest.raises(IndexError):
        episodes[50]
    path = tmp_path / "eps.json.gz"
    episodes.save(path)
    again = rememnav.load_episodes(path)
    assert [e.to_dict() for e in again] == [e.to_dict() for e in episodes]


def test_observation_dtypes_shapes_and_read_only(scene, episodes):
    sim = rememnav.Simulator(scene)
    obs = sim.reset(episodes[0])
    assert obs.step == 0 and not obs.done and obs.size_px == (640, 480)
    assert math.isclose(obs.hfov_rad, math.radians(79.0))
    assert [v.label_deg for v in obs.views] == [30, 90, 150, 210, 270, 330]
    for view in obs.views:
        assert view.rgb.dtype == np.uint8 and view.rgb.shape == (480, 640, 3)
        assert view.depth.dtype == np.float32 and view.depth.shape == (480, 640)
        assert view.semantic.dtype == np.uint32 and view.semantic.shape == (480, 640)
        for a in (view.rgb, view.depth, view.semantic):
            assert a.flags.c_contiguous and not a.flags.writeable
        # The same array object on every access (made once, cached).
        assert view.depth is view.depth
        assert 0.0 <= float(view.depth.min()) and float(view.depth.max()) <= 10.0
    ids = np.unique(np.concatenate([v.semantic.ravel() for v in obs.views]))
    names = obs.instance_categories
    assert all(names[i] for i in ids if i != 0)
    start = episodes[0].start_position
    assert (obs.pose.x, obs.pose.y) == start[:2]


def test_same_seed_same_observations_bit_for_bit(episodes):
    def run():
        sim = rememnav.Simulator(rememnav.Scene.generate(seed=1))
        obs = [sim.reset(episodes[3])]
        for action in [rememnav.MoveAction(1.0, 0.3), rememnav.MoveAction(0.8, -1.2), rememnav.StopAction()]:
            obs.append(sim.step(action))
        return obs, sim.metrics()

    (a, ma), (b, mb) = run(), run()
    assert ma == mb
    assert a[-1].done and mb["stop_called"]
    for x, y in zip(a, b):
        assert x.pose == y.pose
        for vx, vy in zip(x.views, y.views):
            assert vx.rgb.tobytes() == vy.rgb.tobytes()
            assert vx.depth.tobytes() == vy.depth.tobytes()
            assert vx.semantic.tobytes() == vy.semantic.tobytes()
    assert a[1].pose != a[0].pose


def test_render_equals_the_observation(scene, episodes):
    sim = rememnav.Simulator(scene)
    obs = sim.reset(episodes[1])
    views = sim.render(obs.pose)
    assert len(views) == 6
    for from_reset, rendered in zip(obs.views, views):
        assert from_reset.depth.tobytes() == rendered.depth.tobytes()
        assert from_reset.rgb.tobytes() == rendered.rgb.tobytes()
    one = sim.render(obs.pose, view=150)
    assert one.label_deg == 150
    assert one.semantic.tobytes() == obs.view(150).semantic.tobytes()


def test_small_resolution_and_no_privileged_channel(scene, episodes):
    sim = rememnav.Simulator(scene, width=160, height=120, privileged=False)
    obs = sim.reset(episodes[0])
    assert obs.size_px == (160, 120) and obs.instance_categories is None
    assert obs.views[0].semantic is None
    assert obs.views[0].depth.shape == (120, 160)


def test_habitat_pose_round_trip():
    pose = rememnav.Pose(1.5, -2.0, 0.7)
    position, rotation = pose.to_habitat()
    back = rememnav.habitat.pose_from_habitat(position, rotation)
    assert math.isclose(back.x, 1.5, abs_tol=1e-12) and math.isclose(back.y, -2.0, abs_tol=1e-12)
    assert math.isclose(back.yaw_rad, 0.7, abs_tol=1e-12)
    # Habitat: Y up, −Z forward. rememnav +X is Habitat −Z.
    assert position == pytest.approx([2.0, 0.0, -1.5])


def test_the_gil_is_released_while_rendering(scene, episodes):
    """A Python thread keeps running while the simulator renders on another: were the GIL held
    for the whole native call, the counter could not move during it."""
    import threading
    import time

    sim = rememnav.Simulator(scene)
    obs = sim.reset(episodes[0])
    counter = [0]
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            counter[0] += 1

    thread = threading.Thread(target=spin)
    thread.start()
    try:
        time.sleep(0.05)
        moved = []
        for _ in range(5):
            before = counter[0]
            sim.render(obs.pose)  # six views, tens of milliseconds of native work
            moved.append(counter[0] - before)
    finally:
        stop.set()
        thread.join()
    # With the GIL held the spinning thread gets at most a switch or two per call (a handful
    # of increments); released, it runs throughout (thousands).
    assert max(moved) > 1000, moved
