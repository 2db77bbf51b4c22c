"""The agent: full episodes, determinism, user-built observations, memory and goal buffer."""

import math

import numpy as np
import pytest

import rememnav


def run_episode(scene, episode, **agent_args):
    sim = rememnav.Simulator(scene)
    agent = rememnav.Agent(episode.object_category, **agent_args)
    obs = sim.reset(episode)
    actions, records = [], []
    while not obs.done:
        action, record = agent.act(obs)
        actions.append(action)
        records.append(record)
        obs = sim.step(action)
    return sim, agent, actions, records


def test_a_full_episode(scene, episodes):
    sim, agent, actions, records = run_episode(scene, episodes[0])
    m = sim.metrics()
    assert sim.done and 1 <= len(actions) <= 40
    assert [r["step"] for r in records] == list(range(len(records)))
    assert all(isinstance(a, (rememnav.MoveAction, rememnav.StopAction)) for a in actions)
    # The last action ended the episode: STOP, or the 40th step.
    assert isinstance(actions[-1], rememnav.StopAction) or len(actions) == 40
    assert m["stop_called"] == isinstance(actions[-1], rememnav.StopAction)
    assert m["path_length"] > 0 and m["start_distance"] == pytest.approx(episodes[0].geodesic_distance_m)
    assert m["spl"] == pytest.approx(rememnav.spl(m["success"], m["start_distance"], m["path_length"]))
    assert m["success"] == rememnav.success(m["stop_called"], m["distance_to_goal"])
    # Memory: one node per non-stop step, at the step's position, K = 10 at most.
    moves = [r for r in records if r["action"]["type"] == "move"]
    assert len(agent.memory) == min(len(moves), 10)
    assert agent.memory[0]["step"] == moves[-len(agent.memory)]["step"]
    assert all(r["target"] == episodes[0].object_category for r in records)
    for action, record in zip(actions, records):
        if isinstance(action, rememnav.MoveAction):
            assert record["action"] == {"type": "move", "r_m": action.r_m, "theta_rad": action.theta_rad}
        else:
            assert record["action"] == {"type": "stop"}
    buffer = agent.goal_buffer
    if buffer["estimates"]:
        assert buffer["mean"] == pytest.approx(np.mean(buffer["estimates"], axis=0).tolist())


def test_same_seed_same_episode(scene, episodes):
    a = run_episode(scene, episodes[5], seed=3)
    b = run_episode(scene, episodes[5], seed=3)
    assert a[2] == b[2]
    assert a[0].metrics() == b[0].metrics()
    strip = lambda r: {k: v for k, v in r.items() if k != "timings"}
    assert [strip(r) for r in a[3]] == [strip(r) for r in b[3]]


def test_user_built_observation_gives_the_same_decision(scene, episodes):
    # The habitat-lab case: the agent on arrays the caller built (copies of the simulator's).
    sim = rememnav.Simulator(scene)
    obs = sim.reset(episodes[2])
    mine = rememnav.Observation(
        rememnav.Pose(obs.pose.x, obs.pose.y, obs.pose.yaw_rad),
        [np.array(v.rgb) for v in obs.views],
        [np.array(v.depth) for v in obs.views],
        semantic=[np.array(v.semantic) for v in obs.views],
        instance_categories=obs.instance_categories,
        step=obs.step,
    )
    assert mine.views[4].depth.tobytes() == obs.views[4].depth.tobytes()
    target = episodes[2].object_category
    a_action, a_record = rememnav.Agent(target).act(obs)
    b_action, b_record = rememnav.Agent(target).act(mine)
    assert a_action == b_action
    assert a_record["navigate"]["answer"] == b_record["navigate"]["answer"]


def test_non_contiguous_arrays_are_accepted(scene, episodes):
    sim = rememnav.Simulator(scene, width=160, height=120)
    obs = sim.reset(episodes[0])
    flipped = [np.asarray(v.depth)[::-1, ::-1] for v in obs.views]
    mine = rememnav.Observation(obs.pose, [v.rgb for v in obs.views], flipped, hfov_deg=79.0)
    assert mine.views[0].depth.tobytes() == np.ascontiguousarray(flipped[0]).tobytes()


def test_habitat_observation_helper(scene, episodes):
    sim = rememnav.Simulator(scene, width=160, height=120)
    obs = sim.reset(episodes[0])
    position, rotation = obs.pose.to_habitat()
    rgba = [np.concatenate([v.rgb, np.full((120, 160, 1), 255, np.uint8)], axis=2) for v in obs.views]
    depth = [np.where(v.depth == 0, 10.0, v.depth)[..., None] / 10.0 for v in obs.views]  # normalised, clipped
    mine = rememnav.habitat.observation_from_habitat(
        position, rotation, rgba, depth, max_depth_m=10.0, normalized_depth=True
    )
    assert math.isclose(mine.pose.yaw_rad, obs.pose.yaw_rad, abs_tol=1e-9)
    assert mine.views[0].rgb.tobytes() == obs.views[0].rgb.tobytes()
    np.testing.assert_allclose(mine.views[3].depth, obs.views[3].depth, atol=1e-5)
    action, _ = rememnav.Agent(episodes[0].object_category, tagger=None, reasoner=rememnav.OracleReasoner()).act(obs)
    assert isinstance(action, (rememnav.MoveAction, rememnav.StopAction))


def test_config_and_ablations(scene, episodes):
    config = rememnav.AgentConfig(memory_capacity=3, tau_theta_deg=30.0, memory_correction=False,
                                  sampling={"ray_count": 30})
    assert config.memory_capacity == 3 and math.isclose(config.tau_theta_rad, math.radians(30))
    assert config.to_dict()["sampling"]["ray_count"] == 30
    assert config == rememnav.AgentConfig(memory_capacity=3, tau_theta_deg=30.0, memory_correction=False,
                                          sampling={"ray_count": 30})
    _, agent, actions, records = run_episode(scene, episodes[1], config=config)
    assert len(agent.memory) <= 3
    assert all(r["trigger"] is None and r["correction"] is None for r in records)
    # The paper's defaults, and the interpretations' switches (docs/paper-fidelity.md).
    defaults = rememnav.AgentConfig().to_dict()
    assert defaults["correction_context"] is False
    assert defaults["sampling"]["clip_to_obstacles"] is False
    assert defaults["goal_buffer"] == {"clear_when_abandoned": True, "restart_distance_m": 2.0}
    literal = rememnav.AgentConfig(correction_context=True,
                                   goal_buffer={"clear_when_abandoned": False, "restart_distance_m": 0.0})
    assert literal.to_dict()["correction_context"] is True
    assert literal.to_dict()["goal_buffer"]["clear_when_abandoned"] is False
    with pytest.raises(ValueError, match="goal_buffer"):
        rememnav.AgentConfig(goal_buffer={"restart_distance": 1.0})
    # No tagger: grounding is off, as `rememnav eval --tagger none`.
    no_tags = rememnav.Agent("chair", tagger=None)
    assert not no_tags.config.semantic_grounding


def test_config_bounds_are_the_rust_configurations():
    # One set of bounds: `AgentConfig::validate`'s, the same as `rememnav eval`'s flags.
    assert rememnav.AgentConfig.MAX_MEMORY_CAPACITY == 10000
    assert rememnav.AgentConfig.MAX_STEPS == 100000
    assert rememnav.AgentConfig.MAX_TAU_THETA_DEG == 180.0
    widest = rememnav.AgentConfig(memory_capacity=10000, max_steps=100000, tau_theta_deg=180.0)
    assert (widest.memory_capacity, widest.max_steps) == (10000, 100000)
    assert math.isclose(widest.tau_theta_rad, math.pi)
    narrowest = rememnav.AgentConfig(memory_capacity=1, max_steps=1, tau_theta_deg=1e-6)
    assert (narrowest.memory_capacity, narrowest.max_steps) == (1, 1)
    refused = [
        ({"max_steps": 100001}, "max_steps must be 1 to 100000, got 100001"),
        ({"max_steps": 0}, "max_steps must be 1 to 100000, got 0"),
        ({"memory_capacity": 10001}, "memory_capacity must be 1 to 10000, got 10001"),
        ({"memory_capacity": 0}, "memory_capacity must be 1 to 10000, got 0"),
        ({"tau_theta_deg": 180.5}, "tau_theta_deg must be an angle in (0, 180] degrees, got 180.5"),
        ({"tau_theta_deg": 0.0}, "tau_theta_deg must be an angle in (0, 180] degrees, got 0.0"),
        ({"tau_theta_deg": float("nan")}, "tau_theta_deg must be an angle in (0, 180] degrees, got NaN"),
        ({"stop_distance_m": -1.0}, "stop_distance_m must be a finite number > 0, got -1.0"),
        ({"sampling": {"ray_count": 1}}, "sampling.ray_count must be between 2 and 10000, got 1"),
    ]
    for kwargs, message in refused:
        with pytest.raises(ValueError) as error:
            rememnav.AgentConfig(**kwargs)
        assert str(error.value) == f"AgentConfig: {message}", kwargs


def test_backend_reprs_never_show_a_key(monkeypatch):
    monkeypatch.setenv("MY_VLM_KEY", "sk-secret-123")
    vlm = rememnav.OpenAiReasoner("http://localhost:9/v1", "qwen", api_key_env="MY_VLM_KEY")
    # Credentials in the URL are sent as Basic auth, and never shown either.
    basic = rememnav.OpenAiReasoner("http://user:pw@localhost:9/v1?key=k", "qwen")
    ram = rememnav.RamTagger("http://localhost:9", api_key_env="MY_VLM_KEY")
    for text in (repr(vlm), str(vlm.info), repr(basic), str(basic.info), repr(ram), str(ram.info)):
        assert "sk-secret-123" not in text and "pw@" not in text and "key=k" not in text
    assert vlm.info["kind"] == "openai" and vlm.info["model"] == "qwen"
    # Both at once would send two Authorization headers: refused, naming the field, not the secret.
    with pytest.raises(ValueError, match="base_url") as refused:
        rememnav.OpenAiReasoner("http://user:pw@localhost:9/v1", "qwen", api_key_env="MY_VLM_KEY")
    assert "pw" not in str(refused.value) and "sk-secret-123" not in str(refused.value)
