"""The camera: a three-quarter view that fits the arm and what is drawn at its tip."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.viewer.drawing import _homogeneous
from ftarm.viewer.failure import SceneInfo
from ftarm.viewer.stage import _Stage


def _frame_camera(viz: Any, points: NDArray[np.float64]) -> None:
    """Aim the camera at ``points`` [m] from a three-quarter view that fits them.

    The view looks at the points' best-fit plane from its normal, raised and turned a little;
    the distance fits them (in perspective) in a 4:3 window, leaving its bottom quarter free
    for the legend.
    """
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    _, _, vt = np.linalg.svd(points - points.mean(axis=0), full_matrices=True)
    normal = vt[-1]
    if normal @ np.array([0.3, -1.0, 0.5]) < 0:
        normal = -normal
    up = np.array([0.0, 0.0, 1.0])
    side = np.cross(up, normal)
    side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-6 else np.eye(3)[0]
    view = normal + 0.45 * up + 0.35 * side
    view /= np.linalg.norm(view)
    right = np.cross(-view, up)
    right = right / np.linalg.norm(right) if np.linalg.norm(right) > 1e-6 else np.eye(3)[0]
    cam_up = np.cross(right, -view)
    rel = points - centre
    x, y, z = rel @ right, rel @ cam_up, rel @ view
    tan_v = math.tan(math.radians(75.0) / 2)
    tan_h = tan_v * 4 / 3
    top, bottom, half_width = 0.9, 0.45, 0.9  # shares of the half field of view
    dx = 0.5 * float(x.max() + x.min())
    best: tuple[float, float] | None = None
    for dy in np.linspace(float(y.min()), float(y.max()), 41):
        above = np.maximum(y - dy, 0.0) / (top * tan_v)
        below = np.maximum(dy - y, 0.0) / (bottom * tan_v)
        sideways = np.abs(x - dx) / (half_width * tan_h)
        distance = float(np.max(z + np.maximum(np.maximum(above, below), sideways)))
        if best is None or distance < best[0]:
            best = (distance, float(dy))
    assert best is not None
    distance, dy = best
    distance = max(distance, 1e-2)
    target = centre + dx * right + dy * cam_up
    offset = distance * view
    # meshcat 0.3.2's orbit controls always look at the world origin, so the scene moves
    # instead of the camera's target: the target goes to the origin.
    viz.set_transform(_homogeneous(np.eye(3), -target))
    viz["/Cameras/default"].set_transform(np.eye(4))
    # The camera sits in a frame turned +90 deg about x (three.js is y-up): (x, y, z) world
    # offsets are (x, z, -y) there.
    viz["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )


def _scene_points(stage: _Stage, info: SceneInfo) -> NDArray[np.float64]:
    extent = float(info.healthy_radii[0]) * info.scale * 1.35
    tip_box = info.tip + extent * np.array(
        [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float
    )
    return np.vstack([stage.arm_points(info.q), tip_box])
