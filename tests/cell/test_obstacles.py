"""The cell file: every obstacle type, the registry's default cells, and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftarm.arm.registry import robot_names
from ftarm.cell.obstacles import NO_CELL, cell_from_mapping, default_cell, load_cell
from ftarm.exceptions import CellError

TETRAHEDRON_STL = """solid t
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0 1 0
  vertex 1 0 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 0 1
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0 1
  vertex 0 1 0
 endloop
endfacet
facet normal 1 1 1
 outer loop
  vertex 1 0 0
  vertex 0 1 0
  vertex 0 0 1
 endloop
endfacet
endsolid t
"""

FULL_CELL = """
[[obstacle]]
name = "table"
type = "plane"
normal = [0, 0, 2]
position = [0, 0, -0.1]

[[obstacle]]
type = "box"
size = [0.2, 0.4, 0.6]
position = [1, 0, 0]
rpy = [0, 0, 0.5]

[[obstacle]]
type = "sphere"
radius = 0.1
position = [0, 1, 0]

[[obstacle]]
type = "cylinder"
radius = 0.05
length = 0.5

[[obstacle]]
name = "fixture"
type = "mesh"
file = "tet.stl"
scale = 0.1
"""


def write_cell(folder: Path, text: str) -> Path:
    path = folder / "cell.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_every_obstacle_type_loads(tmp_path: Path) -> None:
    (tmp_path / "tet.stl").write_text(TETRAHEDRON_STL, encoding="utf-8")
    cell = load_cell(write_cell(tmp_path, FULL_CELL))
    assert [o.kind for o in cell.obstacles] == ["plane", "box", "sphere", "cylinder", "mesh"]
    assert [o.name for o in cell.obstacles] == ["table", "box2", "sphere3", "cylinder4", "fixture"]
    plane = cell.obstacles[0]
    assert plane.normal == (0.0, 0.0, 1.0)  # normalised
    shape = plane.shape()
    # coal's half-space {x: n.x <= d}: the table top is at z = -0.1
    assert np.allclose(shape.n, [0, 0, 1]) and shape.d == pytest.approx(-0.1)
    assert cell.obstacles[4].shape().num_tris == 4
    assert cell.obstacles[4].scale == (0.1, 0.1, 0.1)
    assert cell.to_dict()["obstacles"][1]["size"] == [0.2, 0.4, 0.6]


@pytest.mark.parametrize("name", robot_names())
def test_every_registry_arm_has_a_default_cell(name: str) -> None:
    cell = default_cell(name)
    assert cell.source == f"{name} default cell"
    for obstacle in cell.obstacles:
        obstacle.shape()
    if name.startswith("planar") or name in ("spatial_4r", "srs_7r"):
        assert cell.obstacles == ()  # no collision geometry: nothing to test
    else:
        assert [o.kind for o in cell.obstacles] == ["plane"]


def test_no_cell_is_empty() -> None:
    assert NO_CELL.obstacles == () and NO_CELL.to_dict() == {"source": "none", "obstacles": []}


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ('[[obstacle]]\ntype = "box"\nsize = [1, 1, 1]\ncolour = "red"\n', "unknown key 'colour'"),
        ('[[obstacle]]\ntype = "cone"\n', "type must be one of"),
        ('[[obstacle]]\ntype = "sphere"\nradius = -1\n', "radius must be a positive number"),
        ('[[obstacle]]\ntype = "sphere"\n', "a sphere needs 'radius'"),
        ('[[obstacle]]\ntype = "box"\nsize = [1, 1]\n', "size must be three finite numbers"),
        ('[[obstacle]]\ntype = "plane"\nnormal = [0, 0, 0]\n', "normal must not be zero"),
        ('[[obstacle]]\ntype = "plane"\nnormal = [0, 0, 1]\nrpy = [0, 0, 1]\n', "not 'rpy'"),
        ('[[obstacle]]\ntype = "mesh"\nfile = "missing.stl"\n', "does not exist"),
        ('[[obstacle]]\ntype = "mesh"\nfile = "cell.toml"\n', "must be an STL, OBJ or DAE"),
        ("obstacles = []\n", "unknown key 'obstacles'"),
        ('[[obstacle]]\nname = "a"\ntype = "sphere"\nradius = 1\n' * 2, "two obstacles"),
        ("[[obstacle]\n", "not valid TOML"),
    ],
)
def test_bad_cells_name_the_problem(tmp_path: Path, text: str, needle: str) -> None:
    with pytest.raises(CellError, match=needle):
        load_cell(write_cell(tmp_path, text))


def test_unreadable_mesh_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "bad.stl").write_text("garbage", encoding="utf-8")
    with pytest.raises(CellError) as info:
        load_cell(write_cell(tmp_path, '[[obstacle]]\ntype = "mesh"\nfile = "bad.stl"\n'))
    message = str(info.value)
    assert "cannot read mesh" in message and "\n" not in message
    assert info.value.obstacle == "mesh1"


def test_missing_cell_file(tmp_path: Path) -> None:
    with pytest.raises(CellError, match=r"cell file .* does not exist"):
        load_cell(tmp_path / "nope.toml")


def test_mapping_source_is_reported() -> None:
    with pytest.raises(CellError) as info:
        cell_from_mapping({"obstacle": [{"type": "box"}]}, source="here", base_dir=Path("."))
    assert info.value.source == "here" and "needs 'size'" in str(info.value)
