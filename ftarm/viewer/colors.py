"""Colours of a scene chosen against the arm's own: the ellipsoid left after a failure must
not vanish inside an arm of its colour (an orange ellipsoid in an orange KUKA).

The arm's colours are those its visual geometry is drawn in: each object's colour from its
description (``meshColor``), and for COLLADA meshes that keep their own materials the diffuse
colours in the file. Distances are CIE76 colour differences (Euclidean in CIELAB, ``Delta E``:
about 2.3 is just noticeable, above 40 two colours are plainly different).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ftarm.viewer.constants import (
    ARROW_COLOR,
    BACKGROUND_RGB,
    FAILURE_COLORS,
    HEALTHY_COLOR,
    LOCKED_LINK_COLOR,
)

#: Smallest colour difference (CIE76 ``Delta E``) wanted between the failure's ellipsoid and
#: any colour of the arm; the first of :data:`FAILURE_COLORS` that far from all is taken.
MIN_DISTANCE = 40.0

RGB = tuple[float, float, float]

_DIFFUSE = re.compile(
    r"<diffuse>\s*<color[^>]*>\s*([0-9.eE+-]+)\s+([0-9.eE+-]+)\s+([0-9.eE+-]+)", re.S
)
_DAE_COLORS: dict[str, tuple[RGB, ...]] = {}


def rgb(color: int) -> RGB:
    """``0xRRGGBB`` as RGB in [0, 1]."""
    return ((color >> 16 & 255) / 255, (color >> 8 & 255) / 255, (color & 255) / 255)


def lab(color: Sequence[float]) -> RGB:
    """CIELAB (D65) of an sRGB colour in [0, 1]."""

    def linear(c: float) -> float:
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

    r, g, b = (linear(min(max(float(c), 0.0), 1.0)) for c in color[:3])
    xyz = (
        (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047,
        0.2126 * r + 0.7152 * g + 0.0722 * b,
        (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883,
    )
    fx, fy, fz = (t ** (1 / 3) if t > 216 / 24389 else (24389 / 27 * t + 16) / 116 for t in xyz)
    return (116 * fy - 16, 500 * (fx - fy), 200 * (fy - fz))


def distance(a: Sequence[float], b: Sequence[float]) -> float:
    """CIE76 colour difference of two sRGB colours in [0, 1] (``Delta E``)."""
    return math.dist(lab(a), lab(b))


def dae_colors(path: str | Path) -> tuple[RGB, ...]:
    """The diffuse colours of a COLLADA file's materials (none when it cannot be read)."""
    key = str(path)
    if key not in _DAE_COLORS:
        try:
            text = Path(path).read_text(encoding="utf-8", errors="replace")
        except OSError:
            text = ""
        found = {tuple(round(float(v), 4) for v in m) for m in _DIFFUSE.findall(text)}
        _DAE_COLORS[key] = tuple(sorted(found))  # type: ignore[arg-type]
    return _DAE_COLORS[key]


def arm_colors(objects: Iterable[Any]) -> list[RGB]:
    """The colours the arm's visual geometry objects are drawn in (see the module's note)."""
    out: list[RGB] = []
    for gobj in objects:
        path = str(getattr(gobj, "meshPath", "") or "")
        if path.lower().endswith(".dae") and not gobj.overrideMaterial:
            out.extend(dae_colors(path))
        else:
            c = gobj.meshColor
            out.append((float(c[0]), float(c[1]), float(c[2])))
    return out


def contrasting_color(
    avoid: Iterable[Sequence[float]], candidates: Sequence[int] = FAILURE_COLORS
) -> int:
    """The first of ``candidates`` at least :data:`MIN_DISTANCE` from every colour of
    ``avoid`` (and from the scene's own: the highlight, the healthy ellipsoid, the arrow, the
    background), else the candidate farthest from them.

    Args:
        avoid: Colours (RGB in [0, 1]) to stay away from, e.g. :func:`arm_colors`.
        candidates: Colours (``0xRRGGBB``) to choose from, preferred first.
    """
    scene = [rgb(c) for c in (LOCKED_LINK_COLOR, HEALTHY_COLOR, ARROW_COLOR)]
    others = [*{tuple(c[:3]) for c in avoid}, *scene, BACKGROUND_RGB]

    def nearest(color: int) -> float:
        return min(distance(rgb(color), o) for o in others)

    for color in candidates:
        if nearest(color) >= MIN_DISTANCE:
            return color
    return max(candidates, key=nearest)


def darker(color: int, share: float = 0.55) -> int:
    """``color`` with each channel scaled by ``share`` (an outline's colour)."""
    r, g, b = (round(255 * c * share) for c in rgb(color))
    return r << 16 | g << 8 | b


__all__ = [
    "MIN_DISTANCE",
    "arm_colors",
    "contrasting_color",
    "dae_colors",
    "darker",
    "distance",
    "lab",
    "rgb",
]
