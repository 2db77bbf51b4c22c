"""Habitat's metrics on plain numbers, and `evaluate` against `rememnav eval`."""

import json
import re
import subprocess

import pytest

import rememnav


def test_success_by_hand():
    assert rememnav.success(True, 0.99) is True
    assert rememnav.success(True, 1.0) is False  # strictly below the success distance
    assert rememnav.success(False, 0.2) is False  # STOP must be called
    assert rememnav.success(True, 0.05, success_distance_m=0.1) is True
    assert rememnav.success(True, 0.2, success_distance_m=0.1) is False
    assert rememnav.success(True, None) is False  # unreachable


def test_spl_by_hand():
    assert rememnav.spl(True, 5.0, 10.0) == 0.5  # 5 / max(5, 10)
    assert rememnav.spl(True, 4.0, 2.0) == 1.0  # a path shorter than d* counts as d*
    assert rememnav.spl(True, 3.0, 4.0) == 0.75
    assert rememnav.spl(False, 3.0, 3.0) == 0.0
    assert rememnav.spl(True, 0.0, 0.0) == 1.0  # pinned: d* = p = 0
    assert rememnav.spl(True, None, 2.0) == 0.0  # pinned: unreachable start


def test_soft_spl_and_episode_metrics_by_hand():
    # (1 − 1/4) · 4 / max(4, 8) = 0.375
    assert rememnav.soft_spl(1.0, 4.0, 8.0) == 0.375
    assert rememnav.soft_spl(5.0, 4.0, 2.0) == 0.0  # further than at the start
    m = rememnav.episode_metrics(True, 0.5, 4.0, 8.0)
    assert m == {"success": True, "spl": 0.5, "soft_spl": 0.4375, "distance_to_goal": 0.5,
                 "start_distance": 4.0, "path_length": 8.0, "stop_called": True}


def test_metrics_reject_bad_numbers():
    with pytest.raises(ValueError, match="path_length_m"):
        rememnav.spl(True, 1.0, -1.0)
    with pytest.raises(ValueError, match="shortest_path_m"):
        rememnav.spl(True, float("nan"), 1.0)
    with pytest.raises(ValueError, match="success_distance_m"):
        rememnav.success(True, 0.5, success_distance_m=0.0)


def comparable(summary):
    # Wall-clock latencies differ between any two runs; the protocol stamp ends with the git
    # revision each binary was built at (the same in scripts/test, not after a partial rebuild).
    # Everything else must be equal.
    same = {k: v for k, v in summary.items() if k != "latency_ms"}
    same["protocol"] = re.sub(r" \([0-9a-f]+[^)]*\)$", "", same["protocol"])
    return same


def test_evaluate_equals_the_cli_summary(cli, tmp_path, capfd):
    options = ["--limit", "4", "--scenes", "builtin-02", "--seed", "5", "--no-record", "--no-maps"]
    cli_out = tmp_path / "cli"
    subprocess.run([str(cli), "eval", *options, "--quiet", "--out", str(cli_out)], check=True,
                   stdout=subprocess.DEVNULL)
    expected = json.loads((cli_out / "summary.json").read_text())
    capfd.readouterr()
    report = rememnav.evaluate(limit=4, scenes=["builtin-02"], seed=5, concurrency=2)
    summary = report.summary
    # The summary is the return value: nothing goes to stdout (the process's, not just Python's).
    assert capfd.readouterr().out == ""
    assert summary["episodes"] == 4 and summary["complete"]
    assert comparable(summary) == comparable(expected)
    assert set(summary["latency_ms"]) == set(expected["latency_ms"])


def test_evaluate_an_episode_set_with_a_config(cli, tmp_path):
    episodes = rememnav.builtin_episodes(seeds=[3])
    file = tmp_path / "three.json"
    episodes.save(file)
    options = ["--episodes", str(file), "--limit", "3", "--no-memory", "--max-steps", "20",
               "--oracle-noise", "none", "--no-record", "--no-maps", "--quiet"]
    cli_out = tmp_path / "cli"
    subprocess.run([str(cli), "eval", *options, "--out", str(cli_out)], check=True, stdout=subprocess.DEVNULL)
    expected = json.loads((cli_out / "summary.json").read_text())
    out = tmp_path / "py"
    config = rememnav.AgentConfig(memory_correction=False, max_steps=20)
    report = rememnav.evaluate(file, config, limit=3, oracle_noise="none", out=out)
    summary = report.summary
    assert report.complete and report.run_dir == out
    assert report.episodes == sorted(lines_of(out), key=lambda l: l["index"])
    assert report.manifest == json.loads((out / "config.json").read_text())
    assert comparable(summary) == comparable(expected)
    assert (out / "episodes.jsonl").is_file() and (out / "config.json").is_file()
    lines = [json.loads(l) for l in (out / "episodes.jsonl").read_text().splitlines()]
    assert [l["episode_id"] for l in sorted(lines, key=lambda l: l["index"])] == [e.episode_id for e in list(episodes)[:3]]
    # The per-episode metrics are the plain-data functions' on the same numbers.
    for l in lines:
        m = rememnav.episode_metrics(l["stop_called"], l["distance_to_goal"], l["start_distance"], l["path_length"])
        assert (m["success"], m["spl"], m["soft_spl"]) == (l["success"], l["spl"], l["soft_spl"])
    # An EpisodeSet object runs the same episodes (written into the run directory).
    again = rememnav.evaluate(episodes, config, limit=3, oracle_noise="none").summary
    assert {k: again[k] for k in ("sr", "spl", "soft_spl", "dtg", "per_category", "failure_modes")} == \
        {k: summary[k] for k in ("sr", "spl", "soft_spl", "dtg", "per_category", "failure_modes")}


def lines_of(run_dir):
    return [json.loads(l) for l in (run_dir / "episodes.jsonl").read_text().splitlines()]


def test_evaluate_takes_the_whole_agent_config_and_refuses_other_types(tmp_path):
    config = rememnav.AgentConfig(stop_distance_m=0.5, max_steps=5)
    report = rememnav.evaluate(config=config, limit=1, out=tmp_path / "r")
    assert report.manifest["agent"]["stop_distance_m"] == 0.5
    assert report.manifest["protocol"]["max_steps"] == 5 == report.manifest["sim"]["max_steps"]
    with pytest.raises(TypeError, match="AgentConfig"):
        rememnav.evaluate(config={"memory_capacity": 3}, limit=1)
