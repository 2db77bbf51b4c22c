"""The cost of scheduling an evaluation on Ray, and how close it comes to ideal throughput.

Two measurements, printed as tables:

1. **Overhead** (the oracle, CPU-bound episodes): episodes per second of ``rememnav.evaluate``
   in one process (``concurrency`` 1 and 2) against ``rememnav.ray.evaluate`` with 1 and 2 local
   workers, in interleaved rounds (this machine's speed drifts), the median of each; split into
   the start-up (to the first episode written: workers started, episodes selected) and the
   steady rate after it.
2. **Throughput against a slow model server**: a stand-in VLM (python/tests/stand_in_vlm.py)
   answering every query after ``--latency`` seconds, ``--in-flight`` episodes in flight over
   ``--workers`` workers. Ideal throughput is ``in_flight / (queries per episode × latency)``
   (each episode's queries are sequential; its rendering and deciding are taken as free);
   achieved is episodes / wall time.

    python python/benchmarks/ray_scheduling.py               # both
    python python/benchmarks/ray_scheduling.py --skip-latency

Needs the wheel and ray installed (``pip install 'rememnav[ray]'``); a release build of the
wheel (``maturin build --release``) gives the representative figures.
"""

import argparse
import os
import pathlib
import shutil
import statistics
import sys
import tempfile
import time

import ray

import rememnav
import rememnav.ray as rray

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))
from stand_in_vlm import StandIn  # noqa: E402


def overhead(args, root):
    config = rememnav.AgentConfig(max_steps=args.max_steps)
    common = dict(limit=args.episodes, config=config, resolution=(args.width, args.height),
                  record=False, maps=False)
    settings = [
        ("one process, concurrency 1", rememnav.evaluate, dict(concurrency=1)),
        ("one process, concurrency 2", rememnav.evaluate, dict(concurrency=2)),
        ("ray, 1 worker", rray.evaluate, dict(workers=1)),
        ("ray, 2 workers", rray.evaluate, dict(workers=2)),
    ]
    results = {name: [] for name, _, _ in settings}
    for r in range(args.repeats):
        for name, run, extra in settings:
            out = os.path.join(root, f"overhead-{r}-{name.replace(' ', '_')}")
            stamps = []
            t = time.perf_counter()
            report = run(out=out, progress=lambda e: stamps.append(time.perf_counter())
                         if e["event"] == "episode" else None, **extra, **common)
            end = time.perf_counter()
            assert report.complete and len(stamps) == args.episodes
            # Start-up: to the first episode written (workers started, episodes selected);
            # steady: the episodes after the first over the time after it.
            results[name].append((args.episodes / (end - t), stamps[0] - t,
                                  (args.episodes - 1) / (stamps[-1] - stamps[0])))
            shutil.rmtree(out, ignore_errors=True)
    med = {name: [statistics.median(x[k] for x in results[name]) for k in range(3)]
           for name in results}
    base = med[settings[0][0]][2]
    print(f"\n## Overhead: {args.episodes} oracle episodes, max_steps {args.max_steps}, "
          f"{args.width}x{args.height}, medians of {args.repeats} interleaved rounds")
    print(f"{'setting':<28} {'episodes/s':>10} {'first episode':>14} {'steady ep/s':>12} "
          f"{'steady vs c=1':>14}")
    for name, _, _ in settings:
        overall, startup, steady = med[name]
        print(f"{name:<28} {overall:>10.2f} {startup:>12.2f} s {steady:>12.2f} "
              f"{steady / base:>13.2f}x")


def latency(args, root):
    config = rememnav.AgentConfig(max_steps=args.latency_steps)
    per_worker = args.in_flight // args.workers
    with StandIn(delay_s=args.latency) as server:
        out = os.path.join(root, "latency")
        stamps = {}
        t = time.perf_counter()
        report = rray.evaluate(out=out, workers=args.workers, concurrency=per_worker,
                               progress=lambda e: stamps.__setitem__(e["event"],
                                                                     time.perf_counter()),
                               vlm_urls=[server.url], tagger="none", limit=args.latency_episodes,
                               config=config, resolution=(args.width, args.height), record=False,
                               maps=False)
        elapsed = time.perf_counter() - t
        assert report.complete, report
        errors = report.summary["failure_modes"].get("error", 0)
        assert errors == 0, f"{errors} episodes ended in an error"
        retries = sum(line["stats"]["retries"] for line in report.episodes)
        queries = server.chat
        peak = server.max_in_flight
    episodes = args.latency_episodes
    per_episode = queries / episodes
    ideal = args.in_flight / (per_episode * args.latency)
    achieved = episodes / elapsed
    # After start-up: from the workers being ready (the `started` event) to the last episode.
    running = episodes / (stamps["episode"] - stamps["started"])
    print(f"\n## Against a model server answering in {args.latency:.1f} s: {episodes} episodes, "
          f"max_steps {args.latency_steps}, {args.in_flight} in flight over {args.workers} workers")
    print(f"queries per episode {per_episode:.2f} (retries {retries}); requests in flight at the "
          f"server: peak {peak}")
    print(f"wall {elapsed:.1f} s (start-up {stamps['started'] - t:.1f} s); ideal {ideal:.3f} "
          f"episodes/s")
    print(f"achieved {achieved:.3f} episodes/s, achieved/ideal {achieved / ideal:.3f}; "
          f"after start-up {running:.3f} episodes/s, {running / ideal:.3f} of ideal")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--max-steps", type=int, default=8)
    p.add_argument("--width", type=int, default=160)
    p.add_argument("--height", type=int, default=120)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--latency", type=float, default=2.0)
    p.add_argument("--latency-episodes", type=int, default=128)
    p.add_argument("--latency-steps", type=int, default=3)
    p.add_argument("--in-flight", type=int, default=64)
    p.add_argument("--workers", type=int, default=4)
    p.add_argument("--cpus", type=int, default=os.cpu_count())
    p.add_argument("--skip-overhead", action="store_true")
    p.add_argument("--skip-latency", action="store_true")
    args = p.parse_args()
    # A worker per CPU for the overhead; the latency run's workers wait on the network, so
    # they reserve no CPU of their own beyond what the cluster has.
    ray.init(num_cpus=max(args.cpus, args.workers), include_dashboard=False, log_to_driver=False)
    root = tempfile.mkdtemp(prefix="rememnav-ray-bench-")
    try:
        print(f"rememnav {rememnav.__version__}, ray {ray.__version__}, {os.cpu_count()} cores")
        if not args.skip_overhead:
            overhead(args, root)
        if not args.skip_latency:
            latency(args, root)
    finally:
        shutil.rmtree(root, ignore_errors=True)
        ray.shutdown()


if __name__ == "__main__":
    main()
