"""The independent re-check of reach's stranded verdicts (scripts/verify/verify_reach.py).

A hand-made reach JSON of the planar 3R arm (three links of 1/3 m), whose answers are known in
closed form: with joint2 locked at t, the tip lies within (2/3) cos(t/2) + 1/3 of the base; with
joint1 locked, the remaining 2R arm reaches every point within 2/3 of joint2's origin.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

_SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "verify" / "verify_reach.py"
_spec = importlib.util.spec_from_file_location("verify_reach", _SCRIPT)
assert _spec is not None and _spec.loader is not None
verify_reach = importlib.util.module_from_spec(_spec)
sys.modules["verify_reach"] = verify_reach  # its dataclasses look their module up
_spec.loader.exec_module(verify_reach)

SEARCH = {"verdict": "search", "starts": 64, "angles": 12, "bisections": 5, "iterations": 100}
CERTIFIED = {"verdict": "certified", "by": "distance bound"}


def _target(xy: list[float], stranded: list[tuple[str, list[float], dict[str, Any]]]) -> Any:
    return {
        "target": xy,
        "reachable": True,
        "tolerant": False,
        "verdict": None,
        "stranded_by": [
            {"joint": j, "intervals": [interval], "verdicts": [v]} for j, interval, v in stranded
        ],
        "witness": None,
    }


def _reach_json() -> dict[str, Any]:
    return {
        "robot": "planar_3r",
        "tip": "tip",
        "task": "planar",
        "joint_names": ["joint1", "joint2", "joint3"],
        "columns": ["x", "y"],
        "angle_resolution": {"joint1": 0.01, "joint2": 0.01, "joint3": 0.01},
        "constraints": {
            "collisions": "not checked",
            "clearance": None,
            "limit_margins": [0.0, 0.0, 0.0],
        },
        "targets": [
            _target(
                [0.9, 0.0],
                [
                    ("joint2", [-0.2, 0.2], SEARCH),  # false: at 0 the tip reaches 1 m
                    ("joint2", [2.3, 2.6], SEARCH),  # true: at most 0.61 m
                ],
            ),
            # false and certified: 0.17 m from joint2's origin, within the 2R arm's 2/3 m
            _target([0.5, 0.0], [("joint1", [-0.3, 0.3], CERTIFIED)]),
            # true and certified: beyond the whole arm's 1 m
            _target([1.2, 0.0], [("joint3", [-3.0, 3.0], CERTIFIED)]),
        ],
    }


@pytest.mark.slow
def test_check_overturns_the_false_verdicts_only(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "reach.json"
    path.write_text(json.dumps(_reach_json()))
    assert verify_reach.main([str(path), "--starts", "16"]) == 0
    lines = capsys.readouterr().out.splitlines()
    overturned = [line for line in lines if "OVERTURNED" in line]
    assert len(overturned) == 2
    assert "joint joint2 interval [-0.2, 0.2] (search) at angle 0:" in overturned[0]
    assert not overturned[0].startswith("BUG")
    assert overturned[1].startswith("BUG: a CERTIFIED verdict has a witness")
    assert "joint joint1 interval [-0.3, 0.3]" in overturned[1]
    errors = [float(line.split("tip error ")[1].split(" m")[0]) for line in overturned]
    assert max(errors) < 1e-6
    assert lines[-1].startswith(
        "4 stranded verdicts checked (2 search, 2 certified), 2 overturned (1 certified: bugs); "
        "effort: 16 random starts per angle"
    )
    # a part of the check finds the same witness: each verdict's starts are its own
    assert verify_reach.main([str(path), "--starts", "16", "--verdicts", "2:3"]) == 0
    part = capsys.readouterr().out.splitlines()
    assert part[0] == overturned[1]
    assert part[1].startswith("verdicts 2:3 of the JSON: 1 stranded verdicts checked")


@pytest.mark.slow
def test_witness_locks_the_joint_and_reaches_the_target() -> None:
    reach, scene, _ = verify_reach.load(json.dumps(_reach_json()), None)
    search = verify_reach.make_search(reach, scene, 0)
    found, _ = search.witness(np.array([0.9, 0.0]), 1, 0.05, 16, np.random.default_rng(0))
    assert found is not None and found.q[1] == 0.05
    assert np.linalg.norm(scene.tip_position(found.q)[:2] - [0.9, 0.0]) < 1e-6
    stranded, best = search.witness(np.array([0.9, 0.0]), 1, 2.45, 16, np.random.default_rng(0))
    assert stranded is None and best > 0.28  # 0.9 - ((2/3) cos(1.225) + 1/3)


def test_bad_verdict_range_is_status_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "reach.json"
    path.write_text(json.dumps(_reach_json()))
    assert verify_reach.main([str(path), "--verdicts", "one"]) == 2
    assert "--verdicts must be A:B" in capsys.readouterr().err


@pytest.mark.parametrize(
    "change",
    [
        lambda r: r.pop("targets"),
        lambda r: r.update(columns=["x", "roll"]),
        lambda r: r["targets"][0]["stranded_by"][0].update(joint="joint9"),
        lambda r: r.update(robot="no_such_arm"),
    ],
    ids=["no targets", "orientation", "unknown joint", "not in registry"],
)
def test_bad_input_is_one_line_and_status_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change: Any
) -> None:
    reach = _reach_json()
    change(reach)
    path = tmp_path / "reach.json"
    path.write_text(json.dumps(reach))
    assert verify_reach.main([str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("verify_reach: error: ")
