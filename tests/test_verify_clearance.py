"""The search's poses against an independent check (scripts/verify/verify_clearance.py).

The script builds the whole URDF with Pinocchio, the BVH collision meshes, the SRDF and the
table itself, and none of ftarm's collision code.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

import ftarm
from ftarm.cell.constraints import Constraints
from ftarm.search.optimize import optimize_pose

_SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "verify" / "verify_clearance.py"
_spec = importlib.util.spec_from_file_location("verify_clearance", _SCRIPT)
assert _spec is not None and _spec.loader is not None
verify_clearance = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(verify_clearance)

JOINTS = [f"panda_joint{i}" for i in range(1, 8)]


def test_independent_check_sees_known_contacts() -> None:
    inside = verify_clearance.verify(
        "panda", JOINTS, [0.737, -0.303, 1.314, -2.939, 0.172, 1.034, 1.145]
    )
    assert inside["min_distance"] < 0 and set(inside["closest_pair"]) == {
        "panda_link1",
        "panda_rightfinger",
    }
    down = [0.0, 1.7, 0.0, -0.3, 0.0, 1.5708, 0.7854]
    table = verify_clearance.verify("panda", JOINTS, down)
    assert table["min_distance"] < -0.1 and table["closest_pair"][1] == "plane0"


@pytest.mark.parametrize("task", ["pose", "position"])
def test_constrained_best_pose_passes_the_independent_check(task: str) -> None:
    arm = ftarm.load_arm("panda", task=task)
    result = optimize_pose(
        arm, effort=0.1, constraints=Constraints(clearance=0.02, limit_margin=0.1)
    )
    check = verify_clearance.verify("panda", list(arm.joint_names), result.q.tolist())
    assert check["pairs"] == 60  # 44 self pairs of the SRDF, 16 moving objects x the table
    assert check["min_distance"] >= 0.02 and check["limit_margin"] >= 0.1 - 1e-12
    assert check["min_distance"] == pytest.approx(result.cell["min_distance"], abs=1e-6)
