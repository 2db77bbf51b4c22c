"""Errors: bad arguments raise ValueError/TypeError naming them; failures raise the RememnavError
subclass of their category."""

import socket

import numpy as np
import pytest

import rememnav


def test_bad_arguments_raise_value_error_naming_them(scene):
    with pytest.raises(ValueError, match="rooms"):
        rememnav.Scene.generate(seed=1, rooms=99)
    with pytest.raises(ValueError, match="memory_capacity"):
        rememnav.AgentConfig(memory_capacity=0)
    with pytest.raises(ValueError, match="sampling.*ray_cout"):
        rememnav.AgentConfig(sampling={"ray_cout": 3})
    with pytest.raises(ValueError, match="target"):
        rememnav.Agent("  ")
    with pytest.raises(ValueError, match="45"):
        rememnav.Simulator(scene).render(rememnav.Pose(1.0, 1.0, 0.0), view=45)
    with pytest.raises(ValueError):
        rememnav.Pose(float("nan"), 0.0, 0.0)
    with pytest.raises(ValueError, match="noise"):
        rememnav.OracleReasoner(noise="loud")
    with pytest.raises(ValueError, match="max_steps"):
        rememnav.Simulator(scene, max_steps=0)
    with pytest.raises(ValueError):
        rememnav.MoveAction(-1.0, 0.0)


def test_bad_types_raise_type_error(scene, episodes):
    sim = rememnav.Simulator(scene)
    sim.reset(episodes[0])
    with pytest.raises(TypeError, match="MoveAction or a StopAction, got tuple"):
        sim.step((1.0, 0.0))
    with pytest.raises(TypeError, match="reasoner"):
        rememnav.Agent("chair", reasoner=42)
    with pytest.raises(TypeError, match="unexpected keyword argument 'taggr'"):
        rememnav.Agent("chair", taggr=None)
    pose = rememnav.Pose(0.0, 0.0, 0.0)
    rgb = [np.zeros((48, 64, 3), np.uint8)] * 6
    with pytest.raises(TypeError, match=r"depth\[0\] must be a numpy.ndarray of dtype float32, got ndarray with dtype float64"):
        rememnav.Observation(pose, rgb, [np.zeros((48, 64))] * 6)
    with pytest.raises(ValueError, match="6 arrays"):
        rememnav.Observation(pose, rgb[:5], [np.zeros((48, 64), np.float32)] * 5)
    with pytest.raises(ValueError, match=r"rgb\[2\] must have shape \[48, 64, 3\]"):
        bad = list(rgb)
        bad[2] = np.zeros((48, 65, 3), np.uint8)
        rememnav.Observation(pose, bad, [np.zeros((48, 64), np.float32)] * 6)


def test_simulator_errors(tmp_path, scene, episodes):
    with pytest.raises(rememnav.SimulatorError, match="missing.rvox"):
        rememnav.Scene.load(tmp_path / "missing.rvox")
    corrupt = tmp_path / "corrupt.rvox"
    corrupt.write_bytes(b"not a scene at all")
    with pytest.raises(rememnav.SceneFileError):
        rememnav.Scene.load(corrupt)
    sim = rememnav.Simulator(scene)
    with pytest.raises(rememnav.SimulatorError, match="reset"):
        sim.step(rememnav.StopAction())
    sim.reset(episodes[0])
    sim.step(rememnav.StopAction())
    with pytest.raises(rememnav.SimulatorError, match="over"):
        sim.step(rememnav.StopAction())
    with pytest.raises(ValueError, match="scene_dir"):
        rememnav.Scene.for_episode(_foreign_episode(tmp_path))


def _foreign_episode(tmp_path):
    # An episode of a scene that is not built in: its file names "house-x".
    eps = rememnav.builtin_episodes(seeds=[1])
    data = eps[0].to_dict()
    assert data["scene_id"] == "builtin-01"
    path = tmp_path / "foreign.json"
    eps.save(path)
    path.write_text(path.read_text().replace("builtin-01", "house-x"))
    return rememnav.load_episodes(path)[0]


def test_oracle_without_the_privileged_channel_is_a_backend_error(scene, episodes):
    sim = rememnav.Simulator(scene, privileged=False)
    obs = sim.reset(episodes[0])
    with pytest.raises(rememnav.BackendError) as caught:
        rememnav.Agent(episodes[0].object_category).act(obs)
    assert not isinstance(caught.value, rememnav.BackendTransientError)
    assert caught.value.kind == "backend"


def test_a_server_that_is_down_is_a_transient_backend_error(scene, episodes):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    vlm = rememnav.OpenAiReasoner(f"http://127.0.0.1:{port}/v1", "qwen", api_key_env="",
                                  http={"max_retries": 0, "connect_timeout_secs": 1.0})
    obs = rememnav.Simulator(scene).reset(episodes[0])
    agent = rememnav.Agent(episodes[0].object_category, reasoner=vlm, tagger=None)
    with pytest.raises(rememnav.BackendTransientError, match=f"127.0.0.1:{port}") as caught:
        agent.act(obs)
    assert caught.value.kind == "backend_transient"


def test_evaluate_setup_errors():
    with pytest.raises(rememnav.SetupError, match="--scenes"):
        rememnav.evaluate(scenes=["builtin-99"], limit=1)
    with pytest.raises(ValueError, match="reasoner: unknown value \"bogus\""):
        rememnav.evaluate(reasoner="bogus", limit=1)
    # A value out of its bounds names the option, its flag and the keyword.
    with pytest.raises(ValueError, match=r"--limit \(Python `limit`\) expects at least 1"):
        rememnav.evaluate(limit=0)
    with pytest.raises(ValueError, match=r"--concurrency \(Python `concurrency`\) expects 1 to 1024"):
        rememnav.evaluate(concurrency=0)
