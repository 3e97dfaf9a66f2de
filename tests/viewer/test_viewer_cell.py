"""The cell in a scene: every obstacle type is drawn where it is, and the closest pair."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ftarm import viewer
from ftarm.cell.collision import Clearance, PairDistance
from ftarm.cell.obstacles import cell_from_mapping

OBSTACLES = [
    {"name": "table", "type": "plane", "normal": [0, 0, 1], "position": [0, 0, -0.2]},
    {"name": "crate", "type": "box", "size": [0.2, 0.3, 0.4], "position": [0.5, 0, 0.2]},
    {"name": "ball", "type": "sphere", "radius": 0.1, "position": [0, 0.5, 0.1]},
    {"name": "post", "type": "cylinder", "radius": 0.05, "length": 1.0, "position": [0, -0.5, 0]},
]


def _commands(viz: object) -> list[dict]:
    return viz.window.commands()  # type: ignore[attr-defined]


def test_every_obstacle_is_drawn_in_place() -> None:
    cell = cell_from_mapping({"obstacle": OBSTACLES}, source="test", base_dir=Path("."))
    viz = viewer.offline_visualizer()
    assert viewer.draw_cell(viz, cell, extent=0.8) == 4
    objects = {c["path"]: c for c in _commands(viz) if c["type"] == "set_object"}
    transforms = {c["path"]: c["matrix"] for c in _commands(viz) if c["type"] == "set_transform"}
    for name in ("table", "crate", "ball", "post"):
        assert f"/meshcat/ftarm/cell/{name}" in objects
    table = np.array(transforms["/meshcat/ftarm/cell/table"]).reshape(4, 4).T
    # the slab's top face is the plane z = -0.2, its normal the slab's z axis
    assert np.allclose(table[:3, 2], [0, 0, 1]) and np.isclose(table[2, 3], -0.2 - 0.002)
    assert np.isclose(np.linalg.det(table[:3, :3]), 1.0)
    post = np.array(transforms["/meshcat/ftarm/cell/post"]).reshape(4, 4).T
    assert np.allclose(post[:3, 1], [0, 0, 1], atol=1e-12) or np.allclose(
        post[:3, 1], [0, 0, -1], atol=1e-12
    )  # meshcat's cylinder axis (y) along coal's z


def test_closest_pair_is_a_line_between_witness_points() -> None:
    viz = viewer.offline_visualizer()
    pair = PairDistance(("a", "b"), 0.1, (0.0, 0.0, 0.0), (0.1, 0.0, 0.0))
    assert viewer.draw_closest_pair(viz, Clearance(0.1, pair, False, "mesh"))
    paths = {c["path"] for c in _commands(viz) if c["type"] == "set_object"}
    assert {"/meshcat/ftarm/closest/line", "/meshcat/ftarm/closest/point1"} <= paths
    assert not viewer.draw_closest_pair(viz, Clearance(np.inf, None, False, "mesh"))
