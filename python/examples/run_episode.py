"""Run one built-in episode with the oracle agent and save every view it saw as PNG files.

    python python/examples/run_episode.py [OUT_DIR]

Writes OUT_DIR/step_<t>_view_<α>.png (colour) and step_<t>_depth_<α>.npy (float32 metres),
then prints the episode's metrics. PNGs are written with the standard library only (zlib).
"""

import os
import struct
import sys
import zlib

import numpy as np

import rememnav


def write_png(path, rgb):
    """A minimal 8-bit RGB PNG writer (no Pillow needed)."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 6)))
        f.write(chunk(b"IEND", b""))


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "episode-images"
    os.makedirs(out, exist_ok=True)
    episode = rememnav.builtin_episodes(seeds=[1])[0]
    sim = rememnav.Simulator(rememnav.Scene.for_episode(episode))
    agent = rememnav.Agent(episode.object_category)
    print(f"{episode.episode_id}: find a {episode.object_category}, d* = {episode.geodesic_distance_m:.2f} m")
    obs = sim.reset(episode)
    while True:
        for view in obs.views:
            write_png(os.path.join(out, f"step_{obs.step:02d}_view_{view.label_deg:03d}.png"), view.rgb)
            np.save(os.path.join(out, f"step_{obs.step:02d}_depth_{view.label_deg:03d}.npy"), view.depth)
        if obs.done:
            break
        action, record = agent.act(obs)
        print(f"step {record['step']}: {action}  (direction {record['final_direction']}, mode {record['mode']})")
        obs = sim.step(action)
    print(sim.metrics())


if __name__ == "__main__":
    main()
