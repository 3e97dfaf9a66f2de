"""The cell in a scene: its obstacles, and the closest pair as a line between witness points.

Both take the visualiser first and add nodes under ``ftarm/cell`` and ``ftarm/closest``; the
scenes of :mod:`ftarm.viewer.scenes` leave them alone, so they can be drawn before or after.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ftarm.cell.collision import Clearance
from ftarm.cell.obstacles import Cell, Obstacle
from ftarm.viewer._meshcat import mg
from ftarm.viewer.constants import CLOSEST_COLOR, OBSTACLE_COLOR
from ftarm.viewer.drawing import _homogeneous, _overlay, _rotation_to, _tube

#: Thickness [m] of the slab that shows a plane.
PLANE_THICKNESS = 0.004


def _obstacle_geometry(obstacle: Obstacle, extent: float) -> tuple[Any, NDArray[np.float64]]:
    """A meshcat geometry of the obstacle and its transform in the base frame."""
    T = np.array(obstacle.placement().homogeneous)
    if obstacle.kind == "plane":
        n = np.array(obstacle.normal)
        R = _rotation_to(n)[:, [0, 2, 1]]  # z along the normal (columns x, z, y of a y-rotation)
        if np.linalg.det(R) < 0:
            R[:, 0] *= -1
        centre = np.array(obstacle.position) - 0.5 * PLANE_THICKNESS * n
        return mg.Box([2 * extent, 2 * extent, PLANE_THICKNESS]), _homogeneous(R, centre)
    if obstacle.kind == "box":
        return mg.Box(list(obstacle.size)), T
    if obstacle.kind == "sphere":
        return mg.Sphere(obstacle.radius), T
    if obstacle.kind == "cylinder":
        # meshcat's cylinder runs along its y axis, coal's along z
        turn = np.eye(4)
        turn[:3, :3] = pin.rpy.rpyToMatrix(np.pi / 2, 0.0, 0.0)
        return mg.Cylinder(obstacle.length, obstacle.radius), T @ turn
    mesh = obstacle.shape()
    vertices = np.asarray(mesh.vertices(), dtype=np.float32)
    faces = np.array(
        [[t[0], t[1], t[2]] for t in (mesh.tri_indices(i) for i in range(mesh.num_tris))],
        dtype=np.uint32,
    )
    return mg.TriangularMeshGeometry(vertices, faces), T


def draw_cell(viz: Any, cell: Cell, extent: float = 1.0) -> int:
    """Draw the cell's obstacles (planes as square slabs ``2 extent`` wide [m]).

    Returns:
        How many obstacles were drawn.
    """
    viz["ftarm/cell"].delete()
    for obstacle in cell.obstacles:
        geometry, T = _obstacle_geometry(obstacle, extent)
        material = mg.MeshLambertMaterial(color=OBSTACLE_COLOR, opacity=0.55, depthWrite=False)
        node = viz[f"ftarm/cell/{obstacle.name}"]
        node.set_object(geometry, material)
        node.set_transform(T)
    return len(cell.obstacles)


def draw_closest_pair(viz: Any, clearance: Clearance, radius: float = 0.003) -> bool:
    """Draw the closest pair: a line between its witness points and a dot at each.

    Returns:
        False when there is no pair to draw.
    """
    viz["ftarm/closest"].delete()
    if clearance.closest is None:
        return False
    p1 = np.array(clearance.closest.point1)
    p2 = np.array(clearance.closest.point2)
    if np.linalg.norm(p2 - p1) > 1e-6:
        viz["ftarm/closest/line"].set_object(
            _tube(np.array([p1, p2]), radius, closed=False), _overlay(CLOSEST_COLOR)
        )
    for name, p in (("point1", p1), ("point2", p2)):
        viz[f"ftarm/closest/{name}"].set_object(mg.Sphere(2 * radius), _overlay(CLOSEST_COLOR))
        viz[f"ftarm/closest/{name}"].set_transform(_homogeneous(np.eye(3), p))
    return True


__all__ = ["PLANE_THICKNESS", "draw_cell", "draw_closest_pair"]
