"""`rememnav.evaluate` over the evaluation library: called again and again in one process, with
a progress callback, and stopped by Ctrl-C (SIGINT) with a resumable run directory."""

import json
import os
import signal
import threading

import pytest

import rememnav

OPTIONS = dict(limit=3, scenes=["builtin-04"], resolution=(96, 72), concurrency=1,
               record=False, maps=False)


def test_evaluate_twice_in_one_process_with_progress(tmp_path):
    reports = []
    for attempt in range(2):
        events = []
        report = rememnav.evaluate(out=tmp_path / f"run{attempt}", progress=events.append, **OPTIONS)
        kinds = [e["event"] for e in events]
        assert kinds == ["started", "episode", "episode", "episode"], kinds
        assert events[0]["total"] == 3 and events[0]["done"] == 0 and not events[0]["resumed"]
        assert [e["done"] for e in events[1:]] == [1, 2, 3]
        assert events[-1]["successes"] == sum(e["episode"]["success"] for e in events[1:])
        ids = sorted((e["episode"]["index"], e["episode"]["episode_id"]) for e in events[1:])
        assert [i for _, i in ids] == [l["episode_id"] for l in report.episodes]
        assert report.complete and report.summary["episodes"] == 3
        assert "protocol: 3 episodes of builtin" in report.table()
        reports.append(report)
    # Same options, same seed: the same episodes and outcomes (wall clock aside).
    strip = lambda lines: [{k: v for k, v in l.items() if k not in ("wall_s", "timings_s", "step_timings_ms")}
                           for l in lines]
    assert strip(reports[0].episodes) == strip(reports[1].episodes)
    # A callback that raises stops the run and its exception comes out.
    def boom(event):
        if event["event"] == "episode":
            raise RuntimeError("enough")
    with pytest.raises(RuntimeError, match="enough"):
        rememnav.evaluate(out=tmp_path / "boom", progress=boom, **OPTIONS)


def test_sigint_raises_keyboard_interrupt_after_writing_the_episodes_in_flight(tmp_path):
    out = tmp_path / "run"

    def interrupt(event):
        # Ctrl-C as a terminal sends it: SIGINT to the process from outside the main thread,
        # which is waiting on the evaluation (or in this callback) while the next episode runs.
        if event["event"] == "episode" and event["done"] == 1:
            threading.Thread(target=os.kill, args=(os.getpid(), signal.SIGINT)).start()

    with pytest.raises(KeyboardInterrupt):
        rememnav.evaluate(out=out, progress=interrupt, **OPTIONS)
    lines = [json.loads(l) for l in (out / "episodes.jsonl").read_text().splitlines()]
    assert 1 <= len(lines) < 3, len(lines)
    assert all(l["error"] is None for l in lines)
    assert (out / "config.json").is_file()
    # Python's own handler is in place (a second evaluate can be interrupted too) …
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    # … and the run resumes: the episodes written are kept, the others run.
    events = []
    report = rememnav.evaluate(out=out, progress=events.append, **OPTIONS)
    assert events[0]["resumed"] and events[0]["done"] == len(lines)
    assert report.complete and len(report.episodes) == 3
    assert [l for l in report.episodes if l["episode_id"] in {x["episode_id"] for x in lines}] == \
        sorted(lines, key=lambda l: l["index"])


def test_shard_auto_reads_a_slurm_array_task(tmp_path, monkeypatch):
    for name in ("SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_MAX", "SLURM_ARRAY_TASK_STEP",
                 "JOB_COMPLETION_INDEX", "REMEMNAV_SHARD_COUNT"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("SLURM_ARRAY_TASK_ID", "1")
    monkeypatch.setenv("SLURM_ARRAY_TASK_COUNT", "2")
    options = dict(OPTIONS, limit=4)
    report = rememnav.evaluate(out=tmp_path / "shard", shard="auto", **options)
    assert report.manifest["episodes"]["shard"] == {"index": 2, "count": 2}
    # Task 1 of 2 is shard 2/2: the selection's positions 1 and 3.
    assert [l["index"] for l in report.episodes] == [1, 3]
    monkeypatch.delenv("SLURM_ARRAY_TASK_ID")
    monkeypatch.delenv("SLURM_ARRAY_TASK_COUNT")
    with pytest.raises(ValueError, match="shard=\"auto\": .*found no scheduler"):
        rememnav.evaluate(out=tmp_path / "none", shard="auto", **options)
    with pytest.raises(ValueError, match="shard: \\(index, count\\) or \"auto\""):
        rememnav.evaluate(out=tmp_path / "bad", shard="half", **options)
