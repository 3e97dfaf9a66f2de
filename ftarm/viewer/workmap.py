"""A workspace map in a scene: its best cells as solid cubes, the others as small points, and
a colour bar, around the arm.

Takes the visualiser first and adds nodes under ``ftarm/map``; the scenes of
:mod:`ftarm.viewer.scenes` leave them alone, so the map can be drawn after the arm. The cells
are coloured on the map's own scale (:func:`ftarm.workmap.figures.map_scale` for a map:
from its smallest to its largest value), the one of its PNG; the page written by
:func:`~ftarm.viewer.page.export_html` shows that scale as a colour bar.
"""

from __future__ import annotations

import html
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.io.figures import MAP_CMAP, MARKER_COLOR, ColourScale, bar_ticks, data_scale
from ftarm.viewer._meshcat import mg
from ftarm.viewer.constants import _COLORBAR_NODE, _COLORBAR_PROPERTY, CLOSEST_COLOR
from ftarm.viewer.drawing import _homogeneous

#: Share of the cells, the best ones, drawn as solid cubes; the others are small points.
SOLID_SHARE = 0.1

# The six faces of a cube: the axis each is normal to, and its side. Each face has its own 4
# corners, so that the faces are shaded flat.
_FACES = [(axis, sign) for axis in range(3) for sign in (-1.0, 1.0)]


@dataclass(frozen=True)
class MapDrawing:
    """How a map was drawn.

    Attributes:
        solid: Cells drawn as solid cubes (the best :data:`SOLID_SHARE`).
        points: Cells drawn as points.
        threshold: Smallest value of a solid cube (unitless).
        scale: The colour scale.
    """

    solid: int
    points: int
    threshold: float
    scale: ColourScale

    @property
    def text(self) -> str:
        """E.g. ``"the best 105 (value >= 0.4312) as solid cubes, 938 as points"``."""
        return (
            f"the best {self.solid} (value >= {self.threshold:.4f}) as solid cubes, "
            f"{self.points} as points"
        )


def map_colors(values: NDArray[np.float64], scale: ColourScale) -> NDArray[np.float64]:
    """RGB colours ``(N, 3)`` in [0, 1] of values on the maps' colour map over ``scale``."""
    from matplotlib import colormaps

    shares = np.array([scale.position(float(v)) for v in np.ravel(values)])
    return np.asarray(colormaps[MAP_CMAP](shares)[:, :3], dtype=float).reshape(-1, 3)


def draw_map(
    viz: Any,
    centres: NDArray[np.float64],
    values: NDArray[np.float64],
    size: float,
    *,
    scale: ColourScale | None = None,
    best: int | None = None,
    label: str = "value in the cell (unitless)",
) -> MapDrawing:
    """Draw reachable cells coloured by their value: the best :data:`SOLID_SHARE` as solid
    cubes of ``0.8 size``, the others as points of ``0.25 size`` that leave the arm in
    sight; the best cell's outline in red; and the colour bar, for the page.

    Args:
        viz: The visualiser.
        centres: Cell centres ``(N, 3)`` [m], base frame (reachable cells only).
        values: Their values (unitless).
        size: Side of a cell [m].
        scale: The colour scale (default: from the smallest to the largest value, as the
            map's PNG).
        best: Row of the best cell in ``centres``, outlined.
        label: What the values are, for the colour bar.

    Returns:
        The :class:`MapDrawing`.
    """
    viz["ftarm/map"].delete()
    values = np.asarray(values, dtype=float)
    centres = np.asarray(centres, dtype=float).reshape(-1, 3)
    scale = data_scale(values) if scale is None else scale
    colors = map_colors(values, scale)
    threshold = float(np.quantile(values, 1 - SOLID_SHARE)) if len(values) else 0.0
    solid = values >= threshold
    if solid.any():
        viz["ftarm/map/solid"].set_object(
            _cubes(centres[solid], colors[solid], 0.8 * size),
            mg.MeshLambertMaterial(vertexColors=True),
        )
    if (~solid).any():
        geometry = mg.PointsGeometry(
            np.asarray(centres[~solid].T, dtype=np.float32),
            color=np.asarray(colors[~solid].T, dtype=np.float32),
        )
        viz["ftarm/map/points"].set_object(geometry, mg.PointsMaterial(size=0.25 * size))
    if best is not None:
        outline = mg.MeshLambertMaterial(color=CLOSEST_COLOR, opacity=0.9, wireframe=True)
        viz["ftarm/map/best"].set_object(mg.Box([size] * 3), outline)
        viz["ftarm/map/best"].set_transform(_homogeneous(np.eye(3), centres[best]))
    viz[_COLORBAR_NODE].set_property(_COLORBAR_PROPERTY, colour_bar_html(scale, label))
    return MapDrawing(int(solid.sum()), int((~solid).sum()), threshold, scale)


def _cubes(centres: NDArray[np.float64], colors: NDArray[np.float64], side: float) -> Any:
    """Cubes of ``side`` [m] at ``centres`` as one triangle mesh with a colour per vertex."""
    corners = []
    for axis, sign in _FACES:
        u, v = (a for a in range(3) if a != axis)
        quad = np.zeros((4, 3))
        quad[:, axis] = sign
        quad[:, u] = [-1, 1, 1, -1]
        quad[:, v] = [-1, -1, 1, 1]
        if np.cross(quad[1] - quad[0], quad[2] - quad[0])[axis] * sign < 0:
            quad = quad[::-1]  # counter-clockwise seen from outside: the face is drawn
        corners.append(quad)
    unit = 0.5 * side * np.vstack(corners)  # (24, 3)
    quads = np.array([[4 * f, 4 * f + 1, 4 * f + 2, 4 * f + 3] for f in range(6)])
    tri = np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])  # (12, 3)
    k = len(centres)
    vertices = (centres[:, None, :] + unit[None, :, :]).reshape(-1, 3)
    faces = (tri[None, :, :] + 24 * np.arange(k)[:, None, None]).reshape(-1, 3)
    vertex_colors = np.repeat(colors, 24, axis=0)
    return mg.TriangularMeshGeometry(
        vertices.astype(np.float32), faces.astype(np.uint32), color=vertex_colors
    )


def colour_bar_html(scale: ColourScale, label: str) -> str:
    """The colour bar of ``scale`` as an HTML fragment for the page: a gradient of the maps'
    colour map, its ticks, the marker (the ideal) when on the scale, and ``data-vmin`` /
    ``data-vmax`` holding the limits exactly (``repr``)."""
    from matplotlib import colormaps

    cmap = colormaps[MAP_CMAP]
    stops = ", ".join(
        f"rgb({', '.join(str(round(255 * c)) for c in cmap(s)[:3])}) {100 * s:.0f}%"
        for s in np.linspace(0, 1, 11)
    )
    parts = [
        f'<div class="cb" data-vmin="{scale.vmin!r}" data-vmax="{scale.vmax!r}"'
        + ("" if scale.marker is None else f' data-marker="{scale.marker!r}"')
        + ">",
        f'<div class="cb-label">{html.escape(label)}</div>',
        f'<div class="cb-bar" style="background: linear-gradient(to top, {stops})">',
    ]
    for tick in bar_ticks(scale):
        parts.append(
            f'<span class="cb-tick" style="bottom: {100 * scale.position(tick):.2f}%">'
            f"{tick:.3g}</span>"
        )
    if scale.marker_inside and scale.marker is not None:
        parts.append(
            f'<span class="cb-tick cb-marker" style="bottom: '
            f'{100 * scale.position(scale.marker):.2f}%; color: {MARKER_COLOR}">'
            f"{html.escape(scale.marker_text)}</span>"
        )
    parts.append("</div>")
    if scale.note:
        parts.append(f'<div class="cb-note">({html.escape(scale.note)})</div>')
    parts.append("</div>")
    return "".join(parts)


__all__ = ["SOLID_SHARE", "MapDrawing", "colour_bar_html", "draw_map", "map_colors"]
