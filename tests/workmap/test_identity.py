"""Tests of a map's identity (``ftarm.workmap.identity``): the arm's tip, tool, task and length
written beside the CSV, and a map replayed on an arm loaded otherwise refused."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ftarm.arm.arm import load_arm
from ftarm.exceptions import InvalidInputError
from ftarm.workmap.identity import (
    check_map_arm,
    check_pose_in_cell,
    identity_path,
    map_identity,
)


def _write(tmp_path: Path, arm, text: str = "x,y,z\n") -> Path:  # type: ignore[no-untyped-def]
    csv_path = tmp_path / f"{arm.name}_map.csv"
    csv_path.write_text(text, encoding="utf-8")
    identity = map_identity(arm, None, 0.1, text)
    identity_path(csv_path).write_text(json.dumps(identity), encoding="utf-8")
    return csv_path


def test_the_same_arm_passes_and_a_map_without_identity_gets_a_note(tmp_path: Path) -> None:
    arm = load_arm("planar_3r", tool=(0.1, 0, 0))
    csv_path = _write(tmp_path, arm)
    identity, note = check_map_arm(csv_path, load_arm("planar_3r", tool=(0.1, 0, 0)))
    assert note is None and identity is not None
    assert identity["tool"] == [0.1, 0, 0] and identity["tip"] == "ftarm_tool"
    identity_path(csv_path).unlink()
    identity, note = check_map_arm(csv_path, arm)
    assert identity is None and note is not None and "cannot be checked" in note


@pytest.mark.parametrize(
    ("made", "replayed", "words"),
    [
        ({"tool": (0.1, 0, 0)}, {}, "tool 0.1,0,0 (here none)"),
        ({}, {"tool": (0.1, 0, 0)}, "tool none (here 0.1,0,0)"),
        ({"tool": (0.1, 0, 0)}, {"tool": (0.2, 0, 0)}, "tool 0.1,0,0 (here 0.2,0,0)"),
        ({"task": "position"}, {}, "task position (here planar)"),
        ({"length": 0.7}, {}, "length 0.7 m (here 1 m)"),
    ],
)
def test_a_map_for_another_tool_task_or_length_is_refused_with_the_way_to_load_it(
    tmp_path: Path, made: dict, replayed: dict, words: str
) -> None:
    csv_path = _write(tmp_path, load_arm("planar_3r", **made))
    with pytest.raises(InvalidInputError, match="was made for another arm") as caught:
        check_map_arm(csv_path, load_arm("planar_3r", **replayed))
    message = str(caught.value)
    assert words in message and "load the arm as the map did (--tip " in message
    if "tool" in made:
        assert "--tool 0.1,0,0" in message


def test_an_identity_of_another_csv_cannot_check_the_map(tmp_path: Path) -> None:
    arm = load_arm("planar_3r")
    csv_path = _write(tmp_path, arm)
    csv_path.write_text("x,y,z\n1,2,3\n", encoding="utf-8")  # rewritten after the identity
    identity, note = check_map_arm(csv_path, load_arm("planar_3r", tool=(0.1, 0, 0)))
    assert identity is None and note is not None and "changed since" in note


def test_a_pose_that_puts_the_tip_outside_its_cube_is_refused(tmp_path: Path) -> None:
    arm = load_arm("planar_3r")
    q = arm.pose("ready")
    _, tip = arm.tip_pose(q)
    check_pose_in_cell("m.csv", arm, q, tip + 0.04, 0.1)  # inside the cube of side 0.1 m
    with pytest.raises(InvalidInputError, match=r"outside its cube.*another tip or tool"):
        check_pose_in_cell("m.csv", load_arm("planar_3r", tool=(0.1, 0, 0)), q, tip, 0.1)
    assert np.all(np.isfinite(tip))
