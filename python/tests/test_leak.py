"""No leak over 1,000 renders: the resident set stays flat while images and arrays come and go."""

import gc
import os

import rememnav


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_no_leak_over_1000_renders(scene, episodes):
    sim = rememnav.Simulator(scene)
    pose = sim.reset(episodes[0]).pose
    one_render_bytes = 640 * 480 * (3 + 4 + 4)  # rgb + depth + semantic

    def render(n):
        for _ in range(n):
            view = sim.render(pose, view=30)
            view.rgb, view.depth, view.semantic  # make every array
        gc.collect()

    render(100)  # warm up: allocator pools, caches
    before = rss_bytes()
    render(1000)
    grown = rss_bytes() - before
    # Keeping every render would grow by 1000 × 3.4 MB; allow 10 renders' worth of noise.
    assert grown < 10 * one_render_bytes, f"RSS grew by {grown / 1e6:.1f} MB over 1,000 renders"
