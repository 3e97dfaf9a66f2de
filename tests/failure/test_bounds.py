"""Tests of ftarm.failure.bounds: the distance bounds never certify a reachable angle."""

from __future__ import annotations

import math

import numpy as np

from ftarm.arm.arm import load_arm
from ftarm.failure.bounds import DistanceBound


def test_the_planar_3r_bounds_are_its_annuli() -> None:
    """For equal links of 1/3 m the healthy reach is 1 m from the base and, with joint 1
    locked at t, 2/3 m from the point (cos t, sin t) / 3: exactly the closed form's."""
    bound = DistanceBound.of(load_arm("planar_3r"))
    assert bound is not None
    assert math.isclose(bound.reach, 1.0) and math.isclose(bound.reach_after, 2 / 3)
    theta = np.linspace(-math.pi, math.pi, 9)
    p = bound.origin_after(theta)[:, :2]
    np.testing.assert_allclose(p, np.stack([np.cos(theta), np.sin(theta)], axis=1) / 3, atol=1e-12)
    np.testing.assert_allclose(bound.healthy_gap(np.array([[1.5, 0.0], [0.5, 0.0]])), [0.5, -0.5])


def test_a_certified_interval_is_out_of_reach_at_every_angle() -> None:
    """Random targets and intervals: whenever the bound certifies one, a dense sample of the
    closed form finds every angle in it out of reach by more than the tolerance, and an
    interval that holds a reachable angle is never certified."""
    bound = DistanceBound.of(load_arm("planar_3r"))
    assert bound is not None
    rng = np.random.default_rng(3)
    tol = 1e-4
    certified = refused = 0
    for _ in range(300):
        x = rng.uniform(-1, 1, 2)
        lo = rng.uniform(-math.pi, math.pi)
        hi = min(math.pi, lo + rng.uniform(0.0, 2.0))
        th = np.linspace(lo, hi, 2001)
        rho = np.hypot(x[0] - np.cos(th) / 3, x[1] - np.sin(th) / 3)
        if bound.certifies(x, lo, hi, tol):
            certified += 1
            assert np.all(rho > 2 / 3 + tol)
        else:
            refused += 1
        if np.any(rho < 2 / 3):
            assert not bound.certifies(x, lo, hi, tol)
    assert certified > 20 and refused > 20


def test_the_panda_is_a_serial_chain_with_a_bound() -> None:
    bound = DistanceBound.of(load_arm("panda", task="position"))
    assert bound is not None and 0.8 < bound.reach < 1.5
    assert bound.reach_after <= bound.reach  # joints 1 and 2 share their origin
