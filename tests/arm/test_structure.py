"""Tests of ftarm.arm.structure: joints whose failure leaves the task singular at every pose."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftarm import load_arm, robot_names
from ftarm.arm.structure import (
    STRUCTURE_RTOL,
    axis_lines,
    explain,
    structural_check,
)
from ftarm.audit.atlas import tasks_for

#: An iiwa-style S-R-S arm whose frames turn by rpy angles written to 11 digits (pi/2 as
#: 1.57079632679), as some published URDFs do: the axes meet only to about 1e-12 m.
IIWA_STYLE = """<?xml version="1.0"?>
<robot name="iiwa_style">
  <link name="base"/>
  {joints}
  <joint name="ee_joint" type="fixed">
    <parent link="l7"/><child link="ee"/><origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <link name="ee"/>
</robot>
"""
FRAMES = [
    ("0 0 0.1575", "0 0 0"),
    ("0 0 0.2025", "1.57079632679 0 3.14159265359"),
    ("0 0.2045 0", "1.57079632679 0 3.14159265359"),
    ("0 0 0.2155", "1.57079632679 0 0"),
    ("0 0.1845 0", "-1.57079632679 3.14159265359 0"),
    ("0 0 0.2155", "1.57079632679 0 0"),
    ("0 0.081 0", "-1.57079632679 3.14159265359 0"),
]


def iiwa_style(tmp_path: Path, frames: list[tuple[str, str]] = FRAMES) -> Path:
    parts = []
    for i, (xyz, rpy) in enumerate(frames, start=1):
        parent = "base" if i == 1 else f"l{i - 1}"
        parts.append(
            f'<joint name="a{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="0 0 1"/>'
            '<limit lower="-2.0" upper="2.0" effort="1" velocity="1"/></joint>'
            f'<link name="l{i}"/>'
        )
    path = tmp_path / "iiwa_style.urdf"
    path.write_text(IIWA_STYLE.format(joints="\n  ".join(parts)))
    return path


def test_srs_elbow_is_intolerant_in_the_pose_task() -> None:
    s = structural_check(load_arm("srs_7r", task="pose"))
    assert s.structurally_intolerant == ("joint4",)
    assert s.fatal and s.redundant and s.spans_task
    assert s.max_locked_ratio[3] == 0.0
    assert np.all(np.delete(s.max_locked_ratio, 3) > 0.1)
    text = s.explanation
    assert text is not None and text.startswith("locking joint4 leaves the pose task singular")
    assert "joint1, joint2 and joint3 meet in one point" in text
    assert "joint5, joint6 and joint7 in another" in text
    assert "distance between the two points cannot change" in text
    assert s.to_dict() == {
        "structurally_intolerant": ["joint4"],
        "structural_explanation": text,
        "nearly_intolerant": [],
        "near_structural_warning": None,
    }


def test_srs_elbow_is_tolerant_in_the_position_task() -> None:
    s = structural_check(load_arm("srs_7r", task="position"))
    assert s.structurally_intolerant == ()
    assert not s.fatal
    assert s.explanation is None
    assert s.max_locked_ratio[3] > 0.1


@pytest.mark.parametrize(
    "name,task", [(name, task) for name in robot_names() for task in tasks_for(name)]
)
def test_registry_arms(name: str, task: str) -> None:
    """No joint of a registry arm is flagged, except the S-R-S elbow in the pose task."""
    arm = load_arm(name, task=task)
    s = structural_check(arm)
    expected = ("joint4",) if (name, task) == ("srs_7r", "pose") else ()
    assert s.structurally_intolerant == expected
    assert s.nearly == ()  # no healthy registry arm is near the verdict
    if arm.n <= arm.m:
        # Not redundant: every failure is fatal by counting, no joint is singled out.
        assert s.fatal and not s.redundant and s.samples == 0
        assert s.explanation is not None and s.explanation.startswith("not redundant")
    elif not expected:
        assert not s.fatal and s.explanation is None
        assert np.all(s.max_locked_ratio > 100 * STRUCTURE_RTOL)


def test_imprecise_urdf_is_caught(tmp_path: Path) -> None:
    arm = load_arm(iiwa_style(tmp_path), tip="ee", task="pose")
    s = structural_check(arm)
    assert s.structurally_intolerant == ("a4",)
    assert 0.0 <= s.max_locked_ratio[3] <= 1e-9  # rounding of the 11-digit angles
    assert "a1, a2 and a3 meet in one point" in (s.explanation or "")
    assert structural_check(arm.with_task("position")).structurally_intolerant == ()


#: rtb-data's KUKA iiwa 14 puts joint a2 0.436 mm off the axis (xyz="-0.00043624 0 0.36").
OFF_AXIS = [FRAMES[0], ("-0.00043624 0 0.2025", FRAMES[1][1]), *FRAMES[2:]]


@pytest.mark.parametrize("method", ["auto", "direct"])
def test_axes_a_fraction_of_a_millimetre_off_are_nearly_intolerant(
    tmp_path: Path, method: str
) -> None:
    arm = load_arm(iiwa_style(tmp_path, OFF_AXIS), tip="ee", task="pose")
    s = structural_check(arm, method=method)
    assert s.structurally_intolerant == () and not s.fatal  # the exact verdict as it was
    assert s.nearly_intolerant == ("a4",)
    text = s.near_warning
    assert text is not None and text.startswith("locking a4 leaves the pose task nearly singular")
    assert "a1, a2 and a3 meet in one point" in text
    assert "miss by up to 0.4" in text  # mm
    assert s.to_dict()["nearly_intolerant"] == ["a4"]
    healthy = structural_check(load_arm(iiwa_style(tmp_path), tip="ee", task="position"))
    assert healthy.nearly == () and healthy.near_warning is None


def test_arm_that_never_spans_its_task() -> None:
    s = structural_check(load_arm("planar_4r", task="position"))
    assert s.fatal and s.redundant and not s.spans_task
    assert s.structurally_intolerant == ()
    assert "never spans the position task" in (s.explanation or "")


def test_check_is_cached_per_arm_and_task() -> None:
    arm = load_arm("srs_7r")
    assert structural_check(arm) is structural_check(arm)
    assert structural_check(arm.with_task("position")) is not structural_check(arm)


@pytest.mark.parametrize("name", ["srs_7r", "panda"])
def test_direct_and_compiled_give_the_same_answer(name: str) -> None:
    """The one-pose commands run the check on NumPy's random poses without the kernels; the
    joints found and the explanation are those of the Sobol poses and the kernels."""
    arm = load_arm(name)
    direct, compiled = structural_check(arm, method="direct"), structural_check(arm)
    assert direct is not compiled  # cached apart
    assert direct.structurally_intolerant == compiled.structurally_intolerant
    assert direct.explanation == compiled.explanation
    # Maxima of the same continuous function over two samples of 2048 poses: close, and
    # both 0 or both far above the tolerance.
    np.testing.assert_allclose(direct.max_locked_ratio, compiled.max_locked_ratio, rtol=0.25)
    healthy = np.ones(arm.n, bool)
    healthy[list(compiled.intolerant)] = False
    assert np.all(direct.max_locked_ratio[healthy] > 1e3 * STRUCTURE_RTOL)


# --------------------------------------------------------------------------------------------
# The geometry, on hand-made spatial Jacobians
# --------------------------------------------------------------------------------------------


def spatial(axes: list[tuple[np.ndarray, np.ndarray]], tip: np.ndarray) -> np.ndarray:
    """Spatial Jacobian (6, n) of revolute axes (point, direction) for a tip point."""
    cols = []
    for point, direction in axes:
        w = direction / np.linalg.norm(direction)
        cols.append(np.concatenate((np.cross(w, tip - point), w)))
    return np.array(cols).T


def test_axis_lines_recovers_points_and_directions() -> None:
    rng = np.random.default_rng(0)
    tip = rng.standard_normal(3)
    axes = [(rng.standard_normal(3), rng.standard_normal(3)) for _ in range(4)]
    dirs, points = axis_lines(spatial(axes, tip), np.zeros(4, dtype=bool))
    for (p, d), u, x in zip(axes, dirs, points, strict=True):
        d = d / np.linalg.norm(d)
        assert abs(abs(u @ d) - 1) < 1e-12
        r = (x + tip) - p  # the recovered point lies on the axis
        assert np.linalg.norm(r - (r @ d) * d) < 1e-12


def test_explain_patterns() -> None:
    rng = np.random.default_rng(1)
    names = [f"j{i}" for i in range(5)]
    P, W, tip = np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([0.3, 0.1, 1.2])
    no_prismatic = np.zeros(5, dtype=bool)
    # j0..j1 through P, j3..j4 through W, j2 anywhere: locking j2 -> two points.
    two = [(P, rng.standard_normal(3)) for _ in range(2)]
    two += [(rng.standard_normal(3), rng.standard_normal(3))]
    two += [(W, rng.standard_normal(3)) for _ in range(2)]
    J = spatial(two, tip)[None]
    pose, position = (0, 1, 2, 3, 4, 5), (0, 1, 2)
    text = explain(J, no_prismatic, pose, 2, names, 1.0, "pose")
    assert text is not None and "j0 and j1 meet in one point and those of j3 and j4" in text
    assert "cannot change" in text
    assert explain(J, no_prismatic, position, 2, names, 1.0, "position") is None
    # All axes but j4 through P: rotations about P only.
    one = [(P, rng.standard_normal(3)) for _ in range(4)] + [(W, rng.standard_normal(3))]
    J = spatial(one, tip)[None]
    assert "meet in one point" in (explain(J, no_prismatic, pose, 4, names, 1.0, "pose") or "")
    assert "sphere" in (explain(J, no_prismatic, position, 4, names, 1.0, "position") or "")
    # Parallel axes.
    par = [(rng.standard_normal(3), np.array([0.0, 0.0, 1.0])) for _ in range(5)]
    J = spatial(par, tip)[None]
    assert "parallel" in (explain(J, no_prismatic, pose, 0, names, 1.0, "pose") or "")
    # No pattern for generic axes, and none with a prismatic joint left.
    gen = [(rng.standard_normal(3), rng.standard_normal(3)) for _ in range(5)]
    J = spatial(gen, tip)[None]
    assert explain(J, no_prismatic, pose, 0, names, 1.0, "pose") is None
    prismatic = np.array([False, True, False, False, False])
    J = spatial(two, tip)[None]
    assert explain(J, prismatic, pose, 2, names, 1.0, "pose") is None


LIFT_URDF = """<?xml version="1.0"?>
<robot name="lift">
  <link name="base"/>
  <joint name="lift" type="prismatic"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="0" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <link name="l1"/>
  {second}
  <joint name="r1" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <link name="l3"/>
  <joint name="r2" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <link name="l4"/>
  <joint name="r3" type="revolute"><parent link="l4"/><child link="l5"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <link name="l5"/>
  <joint name="tip_joint" type="fixed"><parent link="l5"/><child link="tip"/>
    <origin xyz="0.2 0 0"/></joint>
  <link name="tip"/>
</robot>
"""
SECOND_LIFT = """<joint name="lift2" type="prismatic"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="0" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <link name="l2"/>"""
FIXED_LINK = """<joint name="riser" type="fixed"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.1"/></joint>
  <link name="l2"/>"""


def test_a_lift_under_a_planar_arm(tmp_path: Path) -> None:
    """A prismatic lift under a planar 3R arm (position task, n = 4): locking the lift leaves
    parallel axes only, so the tip cannot move along them."""
    path = tmp_path / "lift.urdf"
    path.write_text(LIFT_URDF.format(second=FIXED_LINK))
    s = structural_check(load_arm(path, tip="tip", task="position"))
    assert s.structurally_intolerant == ("lift",)
    assert "axes of the other joints are all parallel" in (s.explanation or "")


def test_numeric_reason_when_no_pattern_is_derived(tmp_path: Path) -> None:
    """In the task y, z, wz only the lift moves the tip along z: locking it leaves a rank of
    2 at every pose. No geometric pattern is claimed for such a task, so the reason is the
    rank that is left. With a second lift, no single failure is fatal."""
    path = tmp_path / "lift2.urdf"
    path.write_text(LIFT_URDF.format(second=SECOND_LIFT))
    arm = load_arm(path, tip="tip", task="y,z,wz", joints=["lift", "r1", "r2", "r3"])
    s = structural_check(arm)
    assert s.structurally_intolerant == ("lift",)
    text = s.explanation or ""
    assert text.startswith("locking lift leaves the y,z,wz task singular at every pose")
    assert "span at most 2 of the 3 task directions" in text
    both = structural_check(load_arm(path, tip="tip", task="y,z,wz"))
    assert both.structurally_intolerant == () and not both.fatal


def test_audit_and_inspect_warn_of_a_nearly_intolerant_joint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from cli_helpers import run

    urdf = str(iiwa_style(tmp_path, OFF_AXIS))
    status, out, err = run(
        capsys, "audit", "--urdf", urdf, "--tip", "ee", "--q", "0.3,0.5,0.2,-1,0.4,0.6,0.1"
    )
    assert status == 0, err
    assert "warning: nearly structurally intolerant: a4: locking a4" in out
    assert "next: the same command with --task position" in out
    status, out, err = run(capsys, "inspect", "--urdf", urdf, "--tip", "ee")
    assert status == 0, err
    assert "dead end: nearly structurally intolerant in the pose task (locking a4" in out
    assert "--task position --q" in out  # the suggested lines run in the position task
