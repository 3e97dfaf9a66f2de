"""A floor for every arm: a description without a cell stands on the plane through its base
(z = 0), ``NO_CELL`` drops it, and a registry-format TOML outside the registry brings its own
``[cell]`` and ``srdf``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftarm.arm.arm import load_arm
from ftarm.arm.registry import get_spec
from ftarm.cell.collision import arm_collision_model, collision_model
from ftarm.cell.constraints import Constraints, portable_constraints, resolve
from ftarm.cell.obstacles import DEFAULT_FLOOR, DEFAULT_FLOOR_SOURCE, NO_CELL
from ftarm.defaults import DEFAULT_CLEARANCE
from ftarm.search.optimize import optimize_pose

BOX_CELL = """
[cell]
[[cell.obstacle]]
name = "bench"
type = "box"
size = [0.4, 0.4, 0.2]
position = [0.6, 0.0, 0.1]
"""


@pytest.fixture
def my_panda(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The Panda's URDF under another name, outside the registry (its package:// meshes found
    through ROS_PACKAGE_PATH)."""
    spec = get_spec("panda")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(spec.package_dirs[0]))
    path = tmp_path / "my_panda.urdf"
    path.write_text(spec.urdf.read_text(encoding="utf-8"), encoding="utf-8")
    return path


def test_a_urdf_without_a_cell_stands_on_the_default_floor(my_panda: Path) -> None:
    arm = load_arm(str(my_panda), tip="panda_hand_tcp")
    model = arm_collision_model(arm)
    assert model.cell is DEFAULT_FLOOR and model.srdf is None
    described = resolve(arm, None).describe()
    assert described["cell"]["source"] == DEFAULT_FLOOR_SOURCE and described["cell_pairs"] > 0
    assert DEFAULT_FLOOR.obstacles[0].to_dict() == {
        "name": "floor",
        "type": "plane",
        "position": [0.0, 0.0, 0.0],
        "normal": [0.0, 0.0, 1.0],
    }
    assert resolve(arm, Constraints(cell=NO_CELL)).describe()["cell_pairs"] == 0


@pytest.mark.slow
def test_the_best_position_pose_keeps_above_the_floor(my_panda: Path) -> None:
    arm = load_arm(str(my_panda), tip="panda_hand_tcp", task="position")
    floor = collision_model(arm.kin, DEFAULT_FLOOR, None)
    result = optimize_pose(arm, effort=0.05, seed=0)
    assert result.cell["constraints"]["cell"]["source"] == DEFAULT_FLOOR_SOURCE
    assert result.cell["clearance_check"]["clear"] is True
    assert result.cell["tip_position"][2] > 0
    assert floor.check(result.q).min_distance >= DEFAULT_CLEARANCE
    # without the floor (--no-cell) the same search puts the arm through it: the old answer
    bare = optimize_pose(arm, effort=0.05, seed=0, constraints=Constraints(cell=NO_CELL))
    assert bare.cell["constraints"]["cell"]["obstacles"] == []
    assert floor.check(bare.q).in_collision


def _toml(folder: Path, name: str, cell: str = "", srdf: bool = True) -> Path:
    """A registry-format TOML outside the registry, for the Panda's URDF."""
    text = (get_spec("panda").file or Path()).read_text(encoding="utf-8")
    text = text.split("\n[cell]")[0].replace('name = "panda"', f'name = "{name}"')
    if not srdf:
        text = "\n".join(line for line in text.splitlines() if not line.startswith("srdf"))
    path = folder / f"{name}.toml"
    path.write_text(text + cell, encoding="utf-8")
    return path


def test_a_toml_outside_the_registry_brings_its_cell_and_srdf(tmp_path: Path) -> None:
    arm = load_arm(str(_toml(tmp_path, "bench_panda", BOX_CELL)))
    model = arm_collision_model(arm)
    assert model.cell.source == "bench_panda.toml [cell]"
    assert [o.name for o in model.cell.obstacles] == ["bench"]
    assert model.srdf == get_spec("panda").srdf and model.pair_source == "srdf"
    options = portable_constraints(arm, resolve(arm, None))  # what workers are sent
    assert options.cell == model.cell and options.srdf == model.srdf


def test_a_toml_without_a_cell_stands_on_the_floor(tmp_path: Path) -> None:
    arm = load_arm(str(_toml(tmp_path, "floor_panda", srdf=False)))
    model = arm_collision_model(arm)
    assert model.cell is DEFAULT_FLOOR and model.srdf is None


def test_a_tool_point_below_the_floor_is_in_contact() -> None:
    """The tool has no geometry in the description: ftarm adds a capsule from the frame it is
    on to the tool point, so a pose that puts the point through the table is a contact even
    when every link is above it."""
    from ftarm.cell.collision import TOOL_OBJECT, TOOL_RADIUS

    bare = load_arm("panda", task="position")
    tooled = load_arm("panda", task="position", tool=(0, 0, 0.3))
    with_tool, without = arm_collision_model(tooled), arm_collision_model(bare)
    assert with_tool.describe()["tool"].startswith(f"a {TOOL_RADIUS * 1e3:g} mm capsule")
    assert without.describe()["tool"] is None
    assert (TOOL_OBJECT, "table") in with_tool.pairs
    # Not tested against the wrist it is mounted on (the links of its joint and the one before).
    assert not any(
        TOOL_OBJECT in p and ("panda_link6" in p or "panda_hand" in p) for p in with_tool.pairs
    )
    found = 0
    for q in tooled.sample(4000, seed=2):
        point_z = tooled.tip_pose(q)[1][2]
        if point_z > -0.02 or not without.is_clear(q, 0.0):
            continue
        check = with_tool.check(q)
        assert check.in_collision
        assert check.closest is not None and set(check.closest.pair) == {TOOL_OBJECT, "table"}
        found += 1
        if found == 3:
            break
    assert found == 3
    # Above the table the capsule's distance is the tool point's height less its radius.
    for q in tooled.sample(400, seed=3):
        R, p = tooled.tip_pose(q)
        flange_z = (p - R @ np.array([0, 0, 0.3]))[2]
        d = with_tool.distances(q)[0]  # every tested pair, on the hulls (a capsule is its own)
        k = with_tool.pairs.index((TOOL_OBJECT, "table"))
        if min(p[2], flange_z) > 0.05:
            assert float(d[k]) == pytest.approx(min(p[2], flange_z) - TOOL_RADIUS, abs=1e-6)


@pytest.mark.slow
def test_the_best_pose_keeps_the_tool_above_the_floor(my_panda: Path) -> None:
    arm = load_arm(str(my_panda), tip="panda_hand_tcp", task="position", tool=(0, 0, 0.2))
    result = optimize_pose(arm, effort=0.05, seed=0)
    assert result.cell["clearance_check"]["clear"] is True
    assert result.cell["tip_position"][2] >= DEFAULT_CLEARANCE + 0.005 - 1e-6
