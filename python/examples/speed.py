"""Simulator speed from Python: panorama renders and steps per second, to compare with the Rust
figures of `rememnav bench render` (same renderer, same machine).

    python python/examples/speed.py

Renders the six 640×480 views at the starts of built-in house 1's 50 episodes (depth and
semantics; colour is shaded only when read, then once more with colour read), and steps an
episode with the oracle agent.
"""

import time

import rememnav


def per_second(n, seconds):
    return f"{n / seconds:7.1f}/s  ({1e3 * seconds / n:6.2f} ms each)"


def main():
    episodes = rememnav.builtin_episodes(seeds=[1])
    sim = rememnav.Simulator(rememnav.Scene.builtin(1))
    poses = [sim.reset(e).pose for e in episodes]
    for label, read_rgb in [("panorama, depth + semantics", False), ("panorama, with colour read", True)]:
        start = time.perf_counter()
        for pose in poses:
            for view in sim.render(pose):
                view.depth
                if read_rgb:
                    view.rgb
        print(f"{label:32s} {per_second(len(poses), time.perf_counter() - start)}")
    steps, start = 0, time.perf_counter()
    env_seconds = 0.0
    for episode in list(episodes)[:10]:
        agent = rememnav.Agent(episode.object_category)
        obs = sim.reset(episode)
        while not obs.done:
            action, _ = agent.act(obs)
            t = time.perf_counter()
            obs = sim.step(action)
            env_seconds += time.perf_counter() - t
            steps += 1
    total = time.perf_counter() - start
    print(f"{'sim.step (moves + 6 views)':32s} {per_second(steps, env_seconds)}")
    print(f"{'agent.act + sim.step':32s} {per_second(steps, total)}")


if __name__ == "__main__":
    main()
