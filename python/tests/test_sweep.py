"""`rememnav.sweep` and the noise options in Python: a 2 × 2 grid returns one row per cell, the
same rows as `rememnav eval sweep`'s `sweep.json`, and resumes; bad names and values raise
`ValueError` before anything runs; the simulator's noise models from a dict, with the true and
believed poses."""

import json
import math

import numpy as np
import pytest

import rememnav

OPTIONS = dict(limit=2, scenes=["builtin-04"], resolution=(96, 72), concurrency=1,
               record=False, maps=False)
CONFIG = rememnav.AgentConfig(max_steps=6)


def test_sweep_returns_a_row_per_cell_and_resumes(tmp_path):
    out = tmp_path / "sweep"
    events = []
    # numpy numbers are numbers too.
    params = {"memory_capacity": [1, np.int64(5)], "odometry_drift": [0.0, np.float64(0.3)]}
    rows = rememnav.sweep(params, config=CONFIG, out=out, progress=events.append, **OPTIONS)
    assert [r["cell"] for r in rows] == [
        "memory_capacity=1__odometry_drift=0",
        "memory_capacity=1__odometry_drift=0.3",
        "memory_capacity=5__odometry_drift=0",
        "memory_capacity=5__odometry_drift=0.3",
    ]
    assert [(r["memory_capacity"], r["odometry_drift"]) for r in rows] == [
        (1, 0.0), (1, 0.3), (5, 0.0), (5, 0.3)]
    for r in rows:
        assert r["episodes"] == 2 and r["errors"] == 0 and r["complete"]
        lo, hi = r["sr_ci95"]
        assert 0.0 <= lo <= r["sr"] <= hi <= 1.0
    cells = [e for e in events if e["event"] == "cell"]
    assert [(e["index"], e["cells"]) for e in cells] == [(1, 4), (2, 4), (3, 4), (4, 4)]
    assert sum(e["event"] == "episode" for e in events) == 8
    report = json.loads((out / "sweep.json").read_text())
    assert [r["sr"] for r in report["rows"]] == [r["sr"] for r in rows]
    assert report["produced_by"].startswith("reasoner oracle")
    for name in ("sweep.csv", "sweep.png", "sweep.svg"):
        assert (out / name).stat().st_size > 0
    manifest = json.loads((out / rows[3]["cell"] / "config.json").read_text())
    assert manifest["sim"]["noise"]["odometry"]["xy_std_m_per_sqrt_m"] == 0.3

    # Again: nothing runs (no episode events), the same rows.
    events.clear()
    again = rememnav.sweep(params, config=CONFIG, out=out, progress=events.append, **OPTIONS)
    assert again == rows
    assert not any(e["event"] == "episode" for e in events)


@pytest.mark.parametrize("params, message", [
    ({"memory": [1]}, "not a sweepable option"),
    ({"memory_capacity": [0]}, "the sweep cell memory_capacity=0"),
    ({"odometry_drift": [2.0]}, "--odometry-drift"),
    ({"agent.modules.memory_correction": ["maybe"]}, "true or false"),
])
def test_bad_sweeps_raise_value_error_before_anything_runs(tmp_path, params, message):
    out = tmp_path / "sweep"
    with pytest.raises(ValueError, match=message):
        rememnav.sweep(params, config=CONFIG, out=out, **OPTIONS)
    assert not out.exists()


def test_evaluate_takes_the_noise_options(tmp_path):
    report = rememnav.evaluate(out=tmp_path / "run", config=CONFIG, odometry_drift=0.1,
                               actuation_noise="r_std_m=0.05", depth_noise=0.01, noise_seed=7,
                               **OPTIONS)
    noise = report.manifest["sim"]["noise"]
    assert noise["seed"] == 7
    assert noise["odometry"]["xy_std_m_per_sqrt_m"] == 0.1
    assert noise["actuation"] == {"r_std_m": 0.05, "theta_std_rad": 0.0,
                                  "heading_slip_std_rad": 0.0}
    assert noise["depth"]["std_m_at_1m"] == 0.01
    assert "odometry-drift" in report.summary["protocol"]
    with pytest.raises(ValueError, match="depth_noise"):
        rememnav.evaluate(out=tmp_path / "bad", depth_noise="sigma=1", **OPTIONS)
    with pytest.raises(ValueError, match="depth_noise"):
        rememnav.evaluate(out=tmp_path / "bad2", depth_noise=5.0, **OPTIONS)


def test_simulator_noise_moves_the_belief_not_the_body(scene, episodes):
    episode = episodes[0]
    clean = rememnav.Simulator(scene, width=64, height=48)
    noisy = rememnav.Simulator(scene, width=64, height=48,
                               noise={"odometry": {"xy_std_m_per_sqrt_m": 0.3,
                                                   "yaw_std_rad_per_sqrt_rad": 0.3}})
    a, b = clean.reset(episode), noisy.reset(episode)
    assert a.pose_source == "ground_truth" and b.pose_source == "odometry"
    move = rememnav.MoveAction(1.0, 0.5)
    for _ in range(4):
        a, b = clean.step(move), noisy.step(move)
    # The bodies went the same way; only the noisy one's belief drifted.
    assert noisy.true_pose.x == clean.true_pose.x and noisy.true_pose.y == clean.true_pose.y
    assert clean.believed_pose.x == clean.true_pose.x
    assert math.hypot(b.pose.x - noisy.true_pose.x, b.pose.y - noisy.true_pose.y) > 0.0
    assert (b.pose.x, b.pose.y) == (noisy.believed_pose.x, noisy.believed_pose.y)
    with pytest.raises(ValueError, match="noise"):
        rememnav.Simulator(scene, noise={"odometry": {"xy": 0.1}})
    with pytest.raises(ValueError, match="noise.depth.dropout_fraction"):
        rememnav.Simulator(scene, noise={"depth": {"dropout_fraction": 1.0}})
