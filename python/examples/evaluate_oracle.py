"""Evaluate the oracle agent on built-in episodes, the same run as `rememnav eval --limit 20`.

    python python/examples/evaluate_oracle.py

Prints the table (as the command line does), then a few numbers from the returned summary, and
compares the paper's full agent with its memory ablation.
"""

import rememnav


def main():
    full = rememnav.evaluate(limit=20, concurrency=2)
    ablated = rememnav.evaluate(limit=20, concurrency=2, config=rememnav.AgentConfig(memory_correction=False))
    for name, s in [("full agent", full), ("w/o memory correction", ablated)]:
        print(f"{name:24s} SR {s['sr']:.3f}  SPL {s['spl']:.3f}  SoftSPL {s['soft_spl']:.3f}  "
              f"stops: {s['failure_modes']}")
    # Per-episode numbers come from the plain-data metrics too:
    print("SPL of a success with d* = 4 m over an 8 m path:", rememnav.spl(True, 4.0, 8.0))


if __name__ == "__main__":
    main()
