"""rememnav.ray on a local Ray cluster the tests start (two CPUs): the distributed run equals the
run in one process, episode for episode; failed tasks and dead workers run again without a
second line; a killed driver resumes; a budget stops the cluster."""

import json
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

import rememnav

if os.environ.get("REMEMNAV_REQUIRE_RAY") == "1":
    import ray  # scripts/test installs it: a missing one is a failure, not a skip
else:
    ray = pytest.importorskip("ray")

import rememnav.ray as rray  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from stand_in_vlm import StandIn  # noqa: E402

#: Small, fast episodes: 40 of them, 4 steps, tiny views; maps and recordings on.
OPTIONS = dict(limit=40, resolution=(96, 72), record=True, maps=True)
TIMINGS = ("wall_s", "timings_s", "step_timings_ms")


def config():
    return rememnav.AgentConfig(max_steps=4)


def stripped(episodes):
    return [{k: v for k, v in line.items() if k not in TIMINGS} for line in episodes]


def summary(report):
    return {k: v for k, v in report.summary.items() if k not in ("latency_ms", "timings_s")}


def lines(run_dir):
    text = (pathlib.Path(run_dir) / "episodes.jsonl").read_text()
    return [json.loads(line) for line in text.splitlines()]


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The run in one process that every distributed run must equal."""
    out = tmp_path_factory.mktemp("local") / "run"
    return rememnav.evaluate(out=out, config=config(), **OPTIONS)


def assert_same_run(report, local):
    assert report.complete
    assert stripped(report.episodes) == stripped(local.episodes)
    assert summary(report) == summary(local)
    written = lines(report.run_dir)
    assert len(written) == 40, "an episode written twice"
    assert sorted(l["episode_id"] for l in written) == sorted(l["episode_id"] for l in local.episodes)
    for kind in ("maps", "recordings"):
        names = sorted(os.listdir(pathlib.Path(report.run_dir) / kind))
        assert names == sorted(os.listdir(pathlib.Path(local.run_dir) / kind)), kind
    # Maps are drawn from the trajectory alone: byte for byte the same.
    for name in os.listdir(pathlib.Path(local.run_dir) / "maps"):
        a = (pathlib.Path(local.run_dir) / "maps" / name).read_bytes()
        assert (pathlib.Path(report.run_dir) / "maps" / name).read_bytes() == a, name
    # The manifest: the same but for run.execution (and run.concurrency).
    ours, theirs = report.manifest, local.manifest
    assert ours["run"]["execution"]["engine"] == "ray"
    assert theirs["run"]["execution"] == {"engine": "local", "workers": 1}
    for key in ours:
        if key != "run":
            assert ours[key] == theirs[key] or key == "versions", key


def test_a_distributed_run_equals_the_run_in_one_process(cluster, local, tmp_path):
    events = []
    report = rray.evaluate(out=tmp_path / "run", config=config(), workers=2, chunk_size=4,
                           progress=events.append, **OPTIONS)
    assert_same_run(report, local)
    execution = report.manifest["run"]["execution"]
    assert execution["workers"] == 2 and execution["chunk_episodes"] == 4
    assert execution["hosts"] and all(isinstance(h, str) for h in execution["hosts"])
    on_disk = json.loads((tmp_path / "run" / "config.json").read_text())
    assert on_disk["run"]["execution"] == execution
    kinds = [e["event"] for e in events]
    assert kinds[0] == "started" and kinds.count("episode") == 40
    assert [e["done"] for e in events if e["event"] == "episode"] == list(range(1, 41))


@pytest.mark.parametrize("fault", ["after:raise", "after:exit", "before:exit"])
def test_a_failed_task_or_a_dead_worker_runs_again_without_a_second_line(
        cluster, local, tmp_path, fault):
    marker = tmp_path / "fault-marker"
    report = rray.evaluate(
        out=tmp_path / "run", config=config(), workers=2, chunk_size=5,
        runtime_env={"env_vars": {rray.FAULT_ENV: f"{fault}:{marker}"}}, **OPTIONS)
    assert marker.exists(), "the fault happened"
    assert_same_run(report, local)


def test_a_chunk_that_keeps_failing_is_written_as_errors_that_resume_runs_again(
        cluster, tmp_path):
    # No retries: the one failure is final for its chunk.
    marker = tmp_path / "fault-marker"
    # Every episode has a line (as for an episode that fails in one process, the run is
    # complete, with errors).
    report = rray.evaluate(out=tmp_path / "run", config=config(), workers=1, chunk_size=5,
                           max_task_retries=0,
                           runtime_env={"env_vars": {rray.FAULT_ENV: f"after:raise:{marker}"}},
                           **OPTIONS)
    assert report.summary["failure_modes"]["error"] == 5
    written = lines(tmp_path / "run")
    errors = [l for l in written if l["error"]]
    assert len(written) == 40 and len(errors) == 5
    message = "the Ray task failed 1 times: RuntimeError: REMEMNAV_RAY_FAULT: a deliberate failure"
    assert all(l["error_kind"] == "internal" and l["error"].startswith(message)
               for l in errors), errors[0]["error"]
    # Resumed: the five run again.
    report = rray.evaluate(out=tmp_path / "run", config=config(), workers=1, **OPTIONS)
    assert report.complete
    assert len(lines(tmp_path / "run")) == 45


DRIVER = textwrap.dedent("""
    import sys, rememnav, rememnav.ray as rray
    def progress(event):
        if event["event"] == "episode":
            print(event["done"], flush=True)
    rray.evaluate(address=sys.argv[1], out=sys.argv[2], config=rememnav.AgentConfig(max_steps=4),
                  workers=2, chunk_size=2, progress=progress, limit=40, resolution=(96, 72),
                  record=True, maps=True)
""")


def test_a_killed_driver_resumes_to_the_same_result(cluster, local, tmp_path):
    out = tmp_path / "run"
    driver = subprocess.Popen([sys.executable, "-c", DRIVER, cluster, str(out)],
                              stdout=subprocess.PIPE, text=True)
    done = 0
    deadline = time.monotonic() + 120
    while done < 10 and time.monotonic() < deadline:
        line = driver.stdout.readline()
        if not line:
            break
        done = int(line)
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    assert 10 <= done < 40, f"the driver was killed after {done} episodes"
    before = len(lines(out))
    assert before >= 10
    report = rray.evaluate(out=out, config=config(), workers=2, **OPTIONS)
    assert_same_run(report, local)
    assert len(lines(out)) == 40


def test_ctrl_c_stops_the_cluster_after_writing_what_runs_and_the_run_resumes(
        cluster, local, tmp_path):
    out = tmp_path / "run"

    def interrupt(event):
        # Ctrl-C as a terminal sends it: SIGINT to the process, while the driver waits on Ray.
        if event["event"] == "episode" and event["done"] == 4:
            threading.Thread(target=os.kill, args=(os.getpid(), signal.SIGINT)).start()

    with pytest.raises(KeyboardInterrupt):
        rray.evaluate(out=out, config=config(), workers=2, chunk_size=2, progress=interrupt,
                      **OPTIONS)
    written = lines(out)
    assert 4 <= len(written) < 40, len(written)
    assert all(l["error"] is None for l in written)
    assert len({l["episode_id"] for l in written}) == len(written)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == len(written) and not summary["complete"]
    # The run directory resumes (here in a run on the cluster again) to the same result.
    report = rray.evaluate(out=out, config=config(), workers=2, **OPTIONS)
    assert_same_run(report, local)


def test_a_budget_stops_the_cluster(cluster, tmp_path):
    with StandIn() as server:
        with pytest.raises(rememnav.RememnavError, match="stopped at the request budget"):
            rray.evaluate(out=tmp_path / "run", config=config(), workers=2, chunk_size=2,
                          vlm_urls=[server.url], tagger="none", max_requests=30,
                          limit=40, resolution=(96, 72))
        sent = server.chat
    assert 0 < sent <= 30, sent
    written = lines(tmp_path / "run")
    assert 0 < len(written) < 40
    # Every line written is a finished episode or one cut short once the budget was spent.
    assert all(l["error"] is None or l["error_kind"] == "budget" for l in written)
    # An episode takes 8 requests (4 steps: a navigate query and an arrow choice each), and a
    # lease covers whole episodes: the 30 requests finish at least two of them (a run in one
    # process starts all its episodes at once and cuts each short).
    assert sum(l["error"] is None for l in written) >= 2
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert not summary["complete"]
    manifest = json.loads((tmp_path / "run" / "config.json").read_text())
    assert manifest["run"]["max_requests"] == 30
    assert manifest["run"]["execution"]["vlm_urls"] == [server.url]


def test_servers_are_assigned_round_robin_by_node_or_by_template(cluster, tmp_path):
    with StandIn() as a, StandIn() as b:
        report = rray.evaluate(out=tmp_path / "rr", config=config(), workers=2, chunk_size=1,
                               vlm_urls=[a.url, b.url], tagger="none", limit=4,
                               resolution=(96, 72))
        assert report.complete and a.chat > 0 and b.chat > 0, (a.chat, b.chat)
        assert report.manifest["run"]["execution"]["url_assignment"] == "round-robin"
        node_ip = ray.util.get_node_ip_address()
        before = b.chat
        report = rray.evaluate(out=tmp_path / "node", config=config(), workers=2,
                               vlm_urls={node_ip: b.url, "10.255.255.1": a.url}, tagger="none",
                               limit=4, resolution=(96, 72))
        assert report.complete and b.chat > before
        port = b.url.rsplit(":", 1)[1]
        report = rray.evaluate(out=tmp_path / "template", config=config(), workers=1,
                               vlm_urls="http://{node_ip}:" + port, tagger="none", limit=2,
                               resolution=(96, 72))
        assert report.complete
        assert report.manifest["run"]["execution"]["url_assignment"] == "template"
        # The manifest names the template as the driver's node fills it in.
        assert report.manifest["reasoner"]["info"]["settings"]["base_url"] == \
            f"http://{node_ip}:{port}"


def test_options_a_cluster_run_does_not_take_are_refused(cluster, tmp_path):
    with pytest.raises(ValueError, match="record_answers and replay"):
        rray.evaluate(out=tmp_path / "a", record_answers=True)
    with pytest.raises(ValueError, match="vlm_urls"):
        rray.evaluate(out=tmp_path / "b", vlm_url="http://x")
    with pytest.raises(ValueError, match="chunk_size"):
        rray.evaluate(out=tmp_path / "c", chunk_size=0)
    with pytest.raises(rememnav.SetupError,
                       match=r"could not start: ValueError: vlm_urls: no server for this worker's "
                             r"node \(IP [0-9.]+, host .+\); the dict names \['10.255.255.1'\]$"):
        rray.evaluate(out=tmp_path / "d", vlm_urls={"10.255.255.1": "http://x/v1"},
                      tagger="none", limit=2)
