"""A limits design in a scene: the failure-tolerant cells as solid green cubes, the cells the
healthy arm reaches inside the box but a lock strands as orange points, and a panel of the
artificial ranges, each a bar inside its joint's limits.

Takes the visualiser first and adds nodes under ``ftarm/limits``; the panel takes the place
of a map's colour bar in the page written by :func:`~ftarm.viewer.page.export_html`.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ftarm.viewer._meshcat import mg
from ftarm.viewer.constants import _COLORBAR_NODE, _COLORBAR_PROPERTY, HEALTHY_COLOR
from ftarm.viewer.workmap import _cubes

#: Colour of a cell reachable inside the box that a lock strands (orange).
STRANDED_COLOR = 0xFF7F0E


@dataclass(frozen=True)
class JointBox:
    """One joint's artificial range inside its limits [rad or m].

    Attributes:
        name: The joint.
        lower, upper: The artificial range.
        limit_lower, limit_upper: The joint's limits.
    """

    name: str
    lower: float
    upper: float
    limit_lower: float
    limit_upper: float

    @property
    def narrowed(self) -> bool:
        """Whether the range is narrower than the limits (by more than 1e-6)."""
        return self.lower > self.limit_lower + 1e-6 or self.upper < self.limit_upper - 1e-6


@dataclass(frozen=True)
class LimitsDrawing:
    """How a design was drawn: ``tolerant`` cubes and ``stranded`` points."""

    tolerant: int
    stranded: int


def _rgb(color: int) -> NDArray[np.float64]:
    return np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255]) / 255.0


def draw_limits(
    viz: object,
    centres: NDArray[np.float64],
    tolerant: NDArray[np.bool_],
    healthy: NDArray[np.bool_],
    size: float,
    boxes: Sequence[JointBox],
) -> LimitsDrawing:
    """Draw FTW(C_A) and the artificial ranges.

    Args:
        viz: The visualiser.
        centres: Cell centres ``(N, 3)`` [m], base frame.
        tolerant: In FTW(C_A) ``(N,)``: solid green cubes of ``0.8 size``.
        healthy: Reachable inside the box ``(N,)``: those not tolerant as orange points.
        size: Side of a cell [m] (a targets file: 2 cm cubes).
        boxes: Every joint's range, for the panel.

    Returns:
        The :class:`LimitsDrawing`.
    """
    node = viz["ftarm/limits"]  # type: ignore[index]
    node.delete()
    centres = np.asarray(centres, dtype=float).reshape(-1, 3)
    side = size if size > 0 else 0.02
    good = np.asarray(tolerant, dtype=bool)
    lost = np.asarray(healthy, dtype=bool) & ~good
    if good.any():
        colors = np.tile(_rgb(HEALTHY_COLOR), (int(good.sum()), 1))
        viz["ftarm/limits/tolerant"].set_object(  # type: ignore[index]
            _cubes(centres[good], colors, 0.8 * side),
            mg.MeshLambertMaterial(vertexColors=True, opacity=0.85, transparent=True),
        )
    if lost.any():
        geometry = mg.PointsGeometry(
            np.asarray(centres[lost].T, dtype=np.float32),
            color=np.asarray(np.tile(_rgb(STRANDED_COLOR), (int(lost.sum()), 1)).T, np.float32),
        )
        viz["ftarm/limits/stranded"].set_object(  # type: ignore[index]
            geometry, mg.PointsMaterial(size=0.35 * side)
        )
    viz[_COLORBAR_NODE].set_property(  # type: ignore[index]
        _COLORBAR_PROPERTY, ranges_html(boxes, int(good.sum()), int(np.sum(healthy)))
    )
    return LimitsDrawing(int(good.sum()), int(lost.sum()))


def ranges_html(boxes: Sequence[JointBox], tolerant: int, healthy: int) -> str:
    """The panel: per joint a grey bar (its limits) with the artificial range in green and
    its numbers [rad], and the counts of the cells drawn."""
    green = f"#{HEALTHY_COLOR:06x}"
    orange = f"#{STRANDED_COLOR:06x}"
    parts = [
        '<div class="cb">',
        '<div class="cb-label">artificial limits C_A (green) inside the joint limits (grey)</div>',
    ]
    for b in boxes:
        span = b.limit_upper - b.limit_lower
        left = 100 * (b.lower - b.limit_lower) / span if span > 0 else 0.0
        width = max(1.0, 100 * (b.upper - b.lower) / span) if span > 0 else 100.0
        weight = "bold" if b.narrowed else "normal"
        parts.append(
            f'<div style="margin: 3px 0; font-weight: {weight}">{html.escape(b.name)} '
            f"{b.lower:.3f}:{b.upper:.3f}"
            '<div style="position: relative; width: 14em; height: 8px; background: #cccccc">'
            f'<div style="position: absolute; left: {left:.2f}%; width: {width:.2f}%; '
            f'height: 8px; background: {green}"></div></div></div>'
        )
    parts.append(
        f'<div class="cb-note"><span style="color: {green}">&#9632;</span> {tolerant} failure '
        f'tolerant; <span style="color: {orange}">&#9679;</span> {healthy - tolerant} reachable '
        "inside the box but stranded by a lock</div>"
    )
    parts.append("</div>")
    return "".join(parts)


__all__ = ["STRANDED_COLOR", "JointBox", "LimitsDrawing", "draw_limits", "ranges_html"]
