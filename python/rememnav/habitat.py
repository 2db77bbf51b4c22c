"""Habitat interop: poses and observations from habitat-lab / habitat-sim values.

Habitat's world is Y up with −Z forward and quaternions ``[x, y, z, w]``; rememnav's is Z up
with yaw counter-clockwise from +X. The conversion itself is the Rust one
(``rememnav_geometry::habitat``, the only place it is written); these helpers only reshape
Habitat's arrays.

The agent needs six views at α = 30, 90, 150, 210, 270, 330 degrees *clockwise* from the
heading. In habitat-sim that is six RGB and six depth sensors on the agent, each with
``orientation = [tilt_rad, -radians(α), 0]`` (a rotation about +Y by −α turns right) at
``position = [0, camera_height_m, 0]``, with ``hfov`` 79 and a 640×480 resolution (or pass
yours to :func:`observation_from_habitat`). See ``python/examples/habitat_loop.py``.
"""

from __future__ import annotations

from typing import Any, Optional, Sequence

import numpy as np

from ._native import Observation, Pose

__all__ = ["pose_from_habitat", "observation_from_habitat", "VIEW_ANGLES_DEG"]

#: The views' angles in degrees, clockwise from the heading, in the order observations take them.
VIEW_ANGLES_DEG = (30, 90, 150, 210, 270, 330)


def _xyzw(rotation: Any) -> list:
    # numpy-quaternion (what habitat-sim returns) has .x .y .z .w; lists and arrays are [x, y, z, w].
    if all(hasattr(rotation, a) for a in ("x", "y", "z", "w")):
        return [float(rotation.x), float(rotation.y), float(rotation.z), float(rotation.w)]
    values = [float(v) for v in np.asarray(rotation, dtype=np.float64).reshape(-1)]
    if len(values) != 4:
        raise ValueError(f"rotation must be a quaternion [x, y, z, w], got {len(values)} values")
    return values


def pose_from_habitat(position: Sequence[float], rotation: Any) -> Pose:
    """The rememnav pose of a Habitat agent state (``state.position``, ``state.rotation``)."""
    xyz = [float(v) for v in np.asarray(position, dtype=np.float64).reshape(-1)]
    if len(xyz) != 3:
        raise ValueError(f"position must be [x, y, z], got {len(xyz)} values")
    return Pose.from_habitat(xyz, _xyzw(rotation))


def observation_from_habitat(
    position: Sequence[float],
    rotation: Any,
    rgb: Sequence[np.ndarray],
    depth: Sequence[np.ndarray],
    *,
    step: int = 0,
    hfov_deg: float = 79.0,
    camera_height_m: float = 0.88,
    camera_tilt_rad: float = -0.25,
    max_depth_m: Optional[float] = None,
    normalized_depth: bool = False,
    min_depth_m: float = 0.0,
) -> Observation:
    """An :class:`Observation` from a Habitat agent state and its six views' sensor arrays.

    ``rgb``: six ``uint8`` (H, W, 3) or (H, W, 4) arrays (RGBA loses its alpha); ``depth``: six
    (H, W) or (H, W, 1) z-depth arrays, in the order of :data:`VIEW_ANGLES_DEG`. With
    ``normalized_depth`` (habitat-lab's ``normalize_depth: True``) depth is mapped back to metres
    with ``min_depth_m`` and ``max_depth_m``. habitat-lab clips far readings to ``max_depth_m``;
    given ``max_depth_m``, readings at or beyond it become 0 ("no hit within range", as rememnav
    reads depth), so the agent does not take them for walls.
    """
    if len(rgb) != 6 or len(depth) != 6:
        raise ValueError(f"rgb and depth must hold 6 views each, got {len(rgb)} and {len(depth)}")
    colours = []
    for i, image in enumerate(rgb):
        a = np.asarray(image)
        if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] not in (3, 4):
            raise TypeError(f"rgb[{i}] must be uint8 of shape (H, W, 3) or (H, W, 4), got {a.dtype} {a.shape}")
        colours.append(np.ascontiguousarray(a[:, :, :3]))
    depths = []
    for i, image in enumerate(depth):
        d = np.asarray(image, dtype=np.float32)
        if d.ndim == 3 and d.shape[2] == 1:
            d = d[:, :, 0]
        if d.ndim != 2:
            raise ValueError(f"depth[{i}] must have shape (H, W) or (H, W, 1), got {d.shape}")
        if normalized_depth:
            if max_depth_m is None:
                raise ValueError("normalized_depth needs max_depth_m")
            d = np.float32(min_depth_m) + d * np.float32(max_depth_m - min_depth_m)
        if max_depth_m is not None:
            d = np.where(d >= np.float32(max_depth_m), np.float32(0.0), d).astype(np.float32)
        depths.append(np.ascontiguousarray(d))
    return Observation(
        pose_from_habitat(position, rotation),
        colours,
        depths,
        step=step,
        hfov_deg=hfov_deg,
        camera_height_m=camera_height_m,
        camera_tilt_rad=camera_tilt_rad,
    )
