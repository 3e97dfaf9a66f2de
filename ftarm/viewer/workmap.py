"""A workspace map in a scene: its cells as coloured cubes (or points) around the arm.

Takes the visualiser first and adds nodes under ``ftarm/map``; the scenes of
:mod:`ftarm.viewer.scenes` leave them alone, so the map can be drawn after the arm.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.viewer._meshcat import mg
from ftarm.viewer.constants import CLOSEST_COLOR
from ftarm.viewer.drawing import _homogeneous

#: Above this many reachable cells the map is drawn as one point cloud instead of cubes.
MAX_CUBES = 1500


def map_colors(values: NDArray[np.float64], vmin: float, vmax: float) -> NDArray[np.float64]:
    """RGB colours ``(N, 3)`` in [0, 1] of values on the viridis scale from ``vmin`` to
    ``vmax``."""
    from matplotlib import colormaps

    scaled = np.clip((values - vmin) / max(vmax - vmin, 1e-300), 0.0, 1.0)
    return np.asarray(colormaps["viridis"](scaled)[:, :3], dtype=float)


def draw_map(
    viz: Any,
    centres: NDArray[np.float64],
    values: NDArray[np.float64],
    size: float,
    *,
    vmin: float | None = None,
    vmax: float | None = None,
    best: int | None = None,
    opacity: float = 0.35,
) -> str:
    """Draw reachable cells coloured by their value (cubes of ``0.8 size``, or points when
    there are more than :data:`MAX_CUBES`), and the best cell's outline in red.

    Args:
        viz: The visualiser.
        centres: Cell centres ``(N, 3)`` [m], base frame (reachable cells only).
        values: Their values (unitless).
        size: Side of a cell [m].
        vmin: Bottom of the colour scale (default: the smallest value).
        vmax: Top of the colour scale (default: the largest value).
        best: Row of the best cell in ``centres``, outlined.
        opacity: Opacity of the cubes.

    Returns:
        ``"cubes"`` or ``"points"``: how the cells were drawn.
    """
    viz["ftarm/map"].delete()
    lo = float(np.min(values)) if vmin is None and len(values) else (vmin or 0.0)
    hi = float(np.max(values)) if vmax is None and len(values) else (vmax or 1.0)
    colors = map_colors(values, lo, hi)
    kind = "cubes" if len(centres) <= MAX_CUBES else "points"
    if kind == "points":
        geometry = mg.PointsGeometry(
            np.asarray(centres.T, dtype=np.float32), color=np.asarray(colors.T, dtype=np.float32)
        )
        viz["ftarm/map/cells"].set_object(geometry, mg.PointsMaterial(size=0.6 * size))
    else:
        box = mg.Box([0.8 * size] * 3)
        for i, (c, rgb) in enumerate(zip(centres, colors, strict=True)):
            color = int(rgb[0] * 255) << 16 | int(rgb[1] * 255) << 8 | int(rgb[2] * 255)
            material = mg.MeshLambertMaterial(color=color, opacity=opacity, depthWrite=False)
            node = viz[f"ftarm/map/cells/{i}"]
            node.set_object(box, material)
            node.set_transform(_homogeneous(np.eye(3), c))
    if best is not None:
        outline = mg.MeshLambertMaterial(color=CLOSEST_COLOR, opacity=0.9, wireframe=True)
        viz["ftarm/map/best"].set_object(mg.Box([size] * 3), outline)
        viz["ftarm/map/best"].set_transform(_homogeneous(np.eye(3), centres[best]))
    return kind


__all__ = ["MAX_CUBES", "draw_map", "map_colors"]
