"""Drawing helpers: what the scenes put in a visualiser besides the arm.

An empty scene, ellipsoids, arrows, tubes and overlay materials, one failure's magenta link
and tip, the legend's entries and animation key frames. Those that draw take the visualiser
(or a :class:`~ftarm.viewer.stage._Stage`) first.
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ftarm.viewer._meshcat import mg
from ftarm.viewer.colors import arm_colors, contrasting_color, darker
from ftarm.viewer.constants import (
    _LEGEND_NODE,
    _LEGEND_PROPERTY,
    ARROW_COLOR,
    BACKGROUND_RGB,
    LOCKED_LINK_COLOR,
    POLYTOPE_COLOR,
)
from ftarm.viewer.failure import SceneInfo
from ftarm.viewer.recorder import SceneRecorder
from ftarm.viewer.stage import _solid_geometry, _Stage


def _reset(viz: Any) -> None:
    viz.delete()
    window = viz.window
    if isinstance(window, SceneRecorder):
        window.tree.animation = None
    viz["/Background"].set_property("top_color", list(BACKGROUND_RGB))
    viz["/Background"].set_property("bottom_color", list(BACKGROUND_RGB))
    viz["/Grid"].set_property("visible", False)
    viz["/Axes"].set_property("visible", False)


def _rotation_to(direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """A rotation whose y axis (three.js's cylinder axis) is ``direction``."""
    y = direction / np.linalg.norm(direction)
    helper = np.eye(3)[int(np.argmin(np.abs(y)))]
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    return np.column_stack([x, y, z])


def _homogeneous(R: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def _draw_ellipsoid(
    viz: Any,
    path: str,
    radii: NDArray[np.float64],
    axes: NDArray[np.float64],
    centre: NDArray[np.float64],
    scale: float,
    color: int,
    opacity: float,
    outline: int | None = None,
) -> None:
    """An ellipsoid [m]; with ``outline``, also its wireframe in that colour drawn over
    everything (no depth test), so that it shows through the arm's meshes."""
    drawn = np.asarray(radii, dtype=float) * scale
    floor = max(1e-4, 0.02 * float(drawn.max(initial=0.0)))
    drawn = np.maximum(drawn, floor)
    material = mg.MeshLambertMaterial(color=color, opacity=opacity, depthWrite=False)
    viz[path].set_object(mg.Ellipsoid(drawn), material)
    viz[path].set_transform(_homogeneous(axes, centre))
    if outline is not None:
        lines = mg.MeshBasicMaterial(
            color=outline, wireframe=True, opacity=0.4, depthTest=False, depthWrite=False
        )
        viz[f"{path}/outline"].set_object(mg.Ellipsoid(drawn), lines)


def _draw_arrow(
    viz: Any,
    path: str,
    origin: NDArray[np.float64],
    direction: NDArray[np.float64],
    length: float,
    color: int,
) -> None:
    """A double-headed arrow [m] through ``origin`` along the axis ``direction``.

    A direction that loses dexterity loses it both ways, so both heads are drawn (and at
    least one is in sight whichever way the camera looks).
    """
    head = 0.22 * length
    shaft = length - head
    radius = 0.03 * length
    material = mg.MeshLambertMaterial(color=color)
    flip = np.diag([1.0, -1.0, -1.0])  # half a turn about x: y goes to -y
    viz[path].set_transform(_homogeneous(_rotation_to(direction), origin))
    viz[f"{path}/shaft"].set_object(mg.Cylinder(2 * shaft, radius), material)
    cone = mg.Cylinder(head, radiusTop=0.0, radiusBottom=2.4 * radius)
    for name, R, sign in (("head", np.eye(3), 1.0), ("tail", flip, -1.0)):
        viz[f"{path}/{name}"].set_object(cone, material)
        viz[f"{path}/{name}"].set_transform(
            _homogeneous(R, np.array([0.0, sign * (shaft + head / 2), 0.0]))
        )


def _draw_failure(stage: _Stage, info: SceneInfo, placements: list[NDArray[np.float64]]) -> str:
    """Magenta link copies, locked ellipsoid and arrow of one failure, in one group node."""
    viz = stage.viz
    group = f"ftarm/failure/{info.joint}"
    for i in stage.link_objects(info.index):
        path = f"{group}/link/{stage.objects[i].name}"
        if stage.solid(path, i, LOCKED_LINK_COLOR, 1.0):
            viz[path].set_transform(stage.solid_transform(i, placements[i]))
    _draw_ellipsoid(
        viz,
        f"{group}/ellipsoid",
        info.locked_radii,
        info.locked_axes,
        info.tip,
        info.scale,
        info.locked_color,
        0.6,
        outline=darker(info.locked_color),
    )
    length = 1.35 * float(info.healthy_radii[0]) * info.scale
    _draw_arrow(viz, f"{group}/arrow", info.tip, info.arrow, length, ARROW_COLOR)
    if info.polytope is not None and info.polytope_scale is not None:
        _draw_polytope(viz, f"{group}/polytope", info.polytope, info.tip, info.polytope_scale)
    return group


def _draw_polytope(
    viz: Any, path: str, vertices: NDArray[np.float64], centre: NDArray[np.float64], scale: float
) -> None:
    """A velocity polytope [m/s] as a wireframe at ``centre``, ``scale`` m per m/s."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(vertices)
    points = (vertices * scale + centre).astype(np.float32)
    faces = hull.simplices.astype(np.uint32)
    material = mg.MeshBasicMaterial(
        color=POLYTOPE_COLOR, wireframe=True, opacity=0.5, transparent=True, depthWrite=False
    )
    viz[path].set_object(mg.TriangularMeshGeometry(points, faces), material)


def _failure_color(stage: _Stage) -> int:
    """The colour of the ellipsoid left after a failure, chosen against the arm's colours."""
    return contrasting_color(arm_colors(stage.objects))


def _highlighted(stage: _Stage, f: int) -> tuple[str, ...]:
    return tuple(
        stage.objects[i].name
        for i in stage.link_objects(f)
        if _solid_geometry(stage.urdf, stage.objects[i]) is not None
    )


def _legend_html(lines: Iterable[tuple[str, int | None]]) -> str:
    out = []
    for k, (text, color) in enumerate(lines):
        swatch = (
            f'<span class="sw" style="background:#{color:06x};border-color:#{darker(color):06x}">'
            "</span>"
            if color is not None
            else ""
        )
        tag = "b" if k == 0 else "span"
        out.append(f"<div>{swatch}<{tag}>{html.escape(text)}</{tag}></div>")
    return "".join(out)


def _set_legend(viz: Any, entries: list[tuple[float, float, list[tuple[str, int | None]]]]) -> None:
    viz[_LEGEND_NODE].set_property(
        _LEGEND_PROPERTY,
        [{"t0": t0, "t1": t1, "html": _legend_html(lines)} for t0, t1, lines in entries],
    )


def _threejs_trs(
    T: NDArray[np.float64],
) -> tuple[list[float], list[float]]:
    """Position and quaternion (x, y, z, w) that three.js's ``Matrix4.decompose`` gives T."""
    A = T[:3, :3]
    s = np.linalg.norm(A, axis=0)
    if np.linalg.det(A) < 0:
        s[0] = -s[0]
    R = A / s
    quat = pin.Quaternion(R)
    quat.normalize()
    return [float(v) for v in T[:3, 3]], [float(v) for v in quat.coeffs()]


def _key_pose(frame: Any, T: NDArray[np.float64]) -> None:
    position, quaternion = _threejs_trs(T)
    frame.set_property("position", "vector3", position)
    frame.set_property("quaternion", "quaternion", quaternion)


def _overlay(color: int) -> Any:
    """A material drawn over everything else (after the opaque objects, no depth test)."""
    return mg.MeshLambertMaterial(color=color, opacity=0.95, depthTest=False, depthWrite=False)


def _tube(
    points: NDArray[np.float64], radius: float, *, closed: bool = True, sides: int = 10
) -> Any:
    """A tube [m] through ``points`` (k, 3), as a triangle mesh."""
    k = len(points)
    tangents = np.roll(points, -1, axis=0) - np.roll(points, 1, axis=0)
    if not closed:
        tangents[0] = points[1] - points[0]
        tangents[-1] = points[-1] - points[-2]
    norms = np.linalg.norm(tangents, axis=1, keepdims=True)
    tangents = np.where(norms > 1e-12, tangents / np.maximum(norms, 1e-12), np.eye(3)[0])
    normal = np.cross(tangents[0], np.eye(3)[int(np.argmin(np.abs(tangents[0])))])
    vertices = []
    for p, t in zip(points, tangents, strict=True):
        n = normal - (normal @ t) * t
        n /= np.linalg.norm(n)
        b = np.cross(t, n)
        for a in np.linspace(0, 2 * math.pi, sides, endpoint=False):
            vertices.append(p + radius * (math.cos(a) * n + math.sin(a) * b))
    faces = []
    for i in range(k if closed else k - 1):
        j = (i + 1) % k
        for s in range(sides):
            t = (s + 1) % sides
            faces.append([i * sides + s, j * sides + s, j * sides + t])
            faces.append([i * sides + s, j * sides + t, i * sides + t])
    return mg.TriangularMeshGeometry(np.array(vertices), np.array(faces))
