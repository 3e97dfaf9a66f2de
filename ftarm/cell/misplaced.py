"""Collision meshes that lie far from their links: a sanity check of a description's geometry.

A description can place its collision meshes in another frame than their links': rtb-data's
ABB IRB140 ships meshes in the world coordinates of a much larger robot (link_6's STL spans
z = 2.7 to 2.9 m while its frame is near the flange), and every clearance ftarm computes with
them is then wrong (inspect's suggested pose was "in contact by 1.24 m"). The mesh of a link
sits at its joint, so the nearest point of its bounding box to the link's frame is a fraction
of the robot's size; ftarm warns when it lies farther than the whole robot's size, the sum of
the offsets between its joints (:func:`robot_size`). On the registry arms the largest ratio is
0.35 (z1's link02; baxter's sonar ring 0.2), on the IRB140 1.1 to 1.5.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

#: A mesh is misplaced when its bounding box's nearest point to its link's frame lies farther
#: than this share of the robot's size.
FAR_SHARE = 1.0


def robot_size(model: Any) -> float:
    """The sum of the offsets between consecutive joints of a Pinocchio model [m]: an upper
    bound on how far any part of the robot reaches from its base."""
    return float(
        sum(np.linalg.norm(model.jointPlacements[i].translation) for i in range(1, model.njoints))
    )


def _nearest(gobj: Any) -> float | None:
    """The distance from the frame of a geometry's parent joint to the nearest point of its
    bounding box [m], or ``None`` for a shape without one (a half-space)."""
    shape = gobj.geometry
    try:
        shape.computeLocalAABB()
        lo, hi = np.array(shape.aabb_local.min_), np.array(shape.aabb_local.max_)
    except (AttributeError, RuntimeError):
        return None
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return None
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    placed = corners @ np.asarray(gobj.placement.rotation).T + np.asarray(
        gobj.placement.translation
    )
    return float(np.linalg.norm(np.clip(0.0, placed.min(axis=0), placed.max(axis=0))))


def misplaced_meshes(model: Any, geom: Any) -> str | None:
    """One warning line naming the collision meshes that lie far from their links, or ``None``.

    Args:
        model: The whole robot's Pinocchio model.
        geom: Its collision ``pin.GeometryModel`` (before any reduction).
    """
    size = robot_size(model)
    if size <= 0:
        return None
    far = []
    for gobj in geom.geometryObjects:
        near = _nearest(gobj)
        if near is not None and near > FAR_SHARE * size:
            link = model.frames[gobj.parentFrame].name
            path = Path(gobj.meshPath or "shape")
            mesh = path.name if path.suffix else f"its {path.name.lower()}"  # BOX: a primitive
            far.append(f"{link} ({mesh}, {near:.2f} m)")
    if not far:
        return None
    shown = ", ".join(far[:6]) + (f" and {len(far) - 6} more" if len(far) > 6 else "")
    return (
        f"collision meshes lie farther from their links' frames than the whole robot's size "
        f"({size:.2f} m, the sum of its joint offsets): {shown}; the description places them in "
        "another frame, so clearances and contacts computed with them are wrong: fix the "
        "meshes' <origin> or the files (--no-collisions leaves them out of optimize, map, "
        "reach and plan)"
    )
