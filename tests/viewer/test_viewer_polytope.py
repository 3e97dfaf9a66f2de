"""The scene's velocity polytope left after a failure: the zonotope of the linear rows at the
joint speed limits, its inradius the audit's speed left, drawn where it says it is."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ftarm
from ftarm.failure.modes import audit_failure_mode
from ftarm.viewer.failure import POLYTOPE_SHARE, failure_summary


@pytest.mark.parametrize("joint", [0, 3, 6])
def test_polytope_is_the_audits_speed_left(joint: int) -> None:
    arm = ftarm.load_arm("panda")
    q = arm.pose("ready")
    info = failure_summary(arm, q, joint)
    audit = audit_failure_mode(arm, q, "locked")
    assert info.speed_left == pytest.approx(audit.joints[joint].capacity.linear, rel=1e-12)
    assert info.polytope is not None and info.polytope_scale is not None
    # Every vertex is a signed sum of the other joints' columns at their limits.
    J = arm.spatial_jacobian(q)[:3]
    v = np.array(audit.limits)
    v[joint] = 0
    support = np.abs(J * v).sum(axis=1)
    assert np.all(np.abs(info.polytope) <= support + 1e-12)
    far = np.linalg.norm(info.polytope, axis=1).max()
    assert far * info.polytope_scale == pytest.approx(
        POLYTOPE_SHARE * info.healthy_radii[0] * info.scale
    )
    legend = " ".join(info.legend_text())
    assert f"{info.speed_left:.3g} m/s guaranteed in every direction" in legend


def test_no_velocity_limits_no_polytope(tmp_path: Path) -> None:
    limit = '<limit lower="-3" upper="3" effort="1" velocity="0"/>'
    text = f"""<robot name="r"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <axis xyz="0 0 1"/>{limit}</joint>
  <joint name="j2" type="revolute"><parent link="b"/><child link="c"/><origin xyz="1 0 0"/>
    <axis xyz="0 0 1"/>{limit}</joint>
  <joint name="j3" type="revolute"><parent link="c"/><child link="d"/><origin xyz="1 0 0"/>
    <axis xyz="0 0 1"/>{limit}</joint></robot>"""
    path = tmp_path / "r.urdf"
    path.write_text(text)
    arm = ftarm.load_arm(str(path), task="planar")
    info = failure_summary(arm, [0.1, 0.5, 0.3], 0)
    assert info.polytope is None and info.speed_left is None
    assert not any("guaranteed" in line for line in info.legend_text())
