"""The README's circle of the IK integrations (one definition) and its dense measure."""

from __future__ import annotations

import numpy as np
import pytest

import ftarm
from ftarm.integrations.circle import (
    BEST_POSE,
    dense_worst_case,
    outside,
    readme_circle,
    start_circle,
)


@pytest.fixture(scope="module")
def arm():
    return ftarm.load_arm("panda")


def test_the_circle_starts_at_the_best_pose_tip_and_closes(arm) -> None:
    path = readme_circle(arm, 201)
    _, tip = arm.tip_pose(BEST_POSE)
    np.testing.assert_allclose(path.goals.values[0, :3], tip, atol=1e-12)
    np.testing.assert_allclose(path.goals.values[-1, :3], tip, atol=1e-9)
    assert len(path.time) == 201 and path.time[-1] == pytest.approx(10.0)
    radius = np.linalg.norm(path.goals.values[:, :3] - (tip - [0.05, 0.0, 0.0]), axis=1)
    np.testing.assert_allclose(radius, 0.05, atol=1e-12)
    assert not BEST_POSE.flags.writeable


def test_the_dense_worst_case_keeps_the_waypoints_and_sees_between_them(arm) -> None:
    """Every ``samples``-th value is a waypoint's; the ones between are the poses interpolated
    linearly between two waypoints."""
    q = np.array(BEST_POSE)
    Q = np.array([q, q + 0.02, q + 0.04])
    dense = dense_worst_case(arm, Q, samples=5)
    at_waypoints = ftarm.fault_tolerance(arm.jacobians(Q, method="direct")).worst_case
    assert dense.shape == (11,)
    np.testing.assert_allclose(dense[::5], at_waypoints, rtol=1e-12)
    middle = ftarm.fault_tolerance(arm.jacobian(q + 0.012)).worst_case
    assert dense[3] == pytest.approx(float(middle), rel=1e-12)
    np.testing.assert_array_equal(dense_worst_case(arm, Q, samples=1), at_waypoints)


def test_outside_leaves_out_the_crossings(arm) -> None:
    path = readme_circle(arm, 11)  # one pose per second, 10 per step: 101 values
    values = np.arange(101.0)  # the value at t is 10 t
    kept = outside(values, path, crossings=(2.0, 7.5), window=0.2)
    assert 20.0 not in kept and 19.0 not in kept and 75.0 not in kept
    assert {17.0, 23.0, 72.0, 78.0} <= set(kept)
    assert len(outside(values, path, crossings=())) == 101


@pytest.mark.parametrize(("plane", "normal"), [("xz", 1), ("yz", 0)])
def test_the_circle_in_another_plane_starts_at_the_same_tip(arm, plane, normal) -> None:
    """The same 5 cm circle from the same tip and orientation, in another plane; in the xy
    plane it is the README's circle itself."""
    path = start_circle(arm, plane, 101)
    R, tip = arm.tip_pose(BEST_POSE)
    points = path.goals.values[:, :3]
    np.testing.assert_allclose(points[0], tip, atol=1e-12)
    np.testing.assert_allclose(points[:, normal], tip[normal], atol=1e-12)  # in the plane
    centre = np.asarray(path.centre)
    np.testing.assert_allclose(np.linalg.norm(points - centre, axis=1), 0.05, atol=1e-12)
    rpy = path.goals.values[:, 3:]
    np.testing.assert_allclose(rpy, np.broadcast_to(rpy[0], rpy.shape), atol=1e-12)
    xy = start_circle(arm, "xy", 101)
    np.testing.assert_array_equal(xy.goals.values, readme_circle(arm, 101).goals.values)
