"""Evaluate the oracle agent on built-in episodes, the same run as `rememnav eval --limit 20`.

    python python/examples/evaluate_oracle.py

Prints progress from the callback, the full agent's table (as the command line prints it), then
the full agent against its memory ablation. These are oracle numbers, not VLM results.
"""

import sys

import rememnav


def progress(event):
    if event["event"] == "episode":
        print(f"\r  {event['done']}/{event['total']} episodes, {event['successes']} successes",
              end="\n" if event["done"] == event["total"] else "", file=sys.stderr, flush=True)


def main():
    full = rememnav.evaluate(limit=20, concurrency=2, progress=progress)
    print(full.table())
    ablated = rememnav.evaluate(limit=20, concurrency=2, progress=progress,
                                config=rememnav.AgentConfig(memory_correction=False))
    for name, report in [("full agent", full), ("w/o memory correction", ablated)]:
        s = report.summary
        print(f"{name:24s} SR {s['sr']:.3f}  SPL {s['spl']:.3f}  SoftSPL {s['soft_spl']:.3f}  "
              f"stops: {s['failure_modes']}")
    # The episodes both runs stopped differently on:
    differ = [(a["episode_id"], a["stop_reason"], b["stop_reason"])
              for a, b in zip(full.episodes, ablated.episodes) if a["success"] != b["success"]]
    print(f"{len(differ)} episodes differ in success:", differ[:5])
    # Per-episode numbers come from the plain-data metrics too:
    print("SPL of a success with d* = 4 m over an 8 m path:", rememnav.spl(True, 4.0, 8.0))


if __name__ == "__main__":
    main()
