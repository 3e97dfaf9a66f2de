"""Tests of ftarm.failure.tolerant_workspace, completion and limits against brute force and
closed forms: forward kinematics of dense joint grids, dense lock angles, the folded links of a
planar 3R with no artificial limits, and P(complete) written out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ftarm.failure.tolerant_workspace as tw
from ftarm.exceptions import InvalidInputError, LockRangeError
from ftarm.failure.completion import check_probabilities, completion_probability
from ftarm.failure.limits import design_limits
from ftarm.failure.tolerant_workspace import PlanarChain, planar_chain

PI = math.pi
L = 1.0 / 3.0
CHAIN = PlanarChain((L, L, L), (-PI, -PI, -PI), (PI, PI, PI))
BOX = (np.array([-1.0, -0.5, -2.0]), np.array([1.5, 1.8, 0.3]))


def grid(size: float, reach: float = 1.0) -> np.ndarray:
    xs = np.arange(-reach + size / 2, reach, size)
    X, Y = np.meshgrid(xs, xs)
    return np.stack([X.ravel(), Y.ravel()], axis=1)


def brute_reach(chain: PlanarChain, targets: np.ndarray, lower, upper, steps: int) -> np.ndarray:
    """Distance from each target to the nearest tip of a steps^3 grid of joint values."""
    axes = [np.linspace(lo, hi, steps) for lo, hi in zip(lower, upper, strict=True)]
    Q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    tips = chain.tip(Q)
    from scipy.spatial import cKDTree

    return cKDTree(tips).query(targets)[0]


def test_no_artificial_limits_leave_no_tolerant_workspace() -> None:
    """Joint 2 may lock at π: links 1 and 2 fold (L12 = 0) and only the circle |p| = l3 is left."""
    targets = grid(0.02)
    result = CHAIN.evaluate(targets, CHAIN.lower, CHAIN.upper)
    assert result.healthy.sum() * 0.02**2 == pytest.approx(PI, rel=0.01)
    assert not result.tolerant.any()
    folded = CHAIN.locked_reach(targets, 1, PI)
    assert not folded.any()  # the circle has area 0: no square centre is on it
    r = np.linspace(0.01, 0.99, 50)
    on_circle = CHAIN.locked_reach(np.stack([L + 0 * r, 0 * r], axis=1), 1, PI)
    assert on_circle.all()  # ... but points of the circle itself are reached
    assert (CHAIN.shares(targets, CHAIN.lower, CHAIN.upper)[:, 1] < 1).all()


def test_box_reach_matches_forward_kinematics_brute_force() -> None:
    targets = grid(0.025)
    exact = CHAIN.box_reach(targets, *BOX)
    distance = brute_reach(CHAIN, targets, *BOX, steps=90)
    # Grid step 0.07 rad moves the tip at most 3 * 0.07 * 1/3 = 0.07 m; far from the boundary
    # the two must agree.
    assert exact[distance < 1e-3].all()
    assert not exact[distance > 0.08].any()
    assert exact.sum() > 100 and (~exact).sum() > 100


def test_box_reach_has_no_false_negatives() -> None:
    rng = np.random.default_rng(3)
    Q = rng.uniform(*BOX, size=(3000, 3))
    assert CHAIN.box_reach(CHAIN.tip(Q), *BOX).all()
    for joint in range(3):
        assert CHAIN.locked_reach(CHAIN.tip(Q), joint, Q[:, joint], *BOX).all()


def test_interior_self_motion_is_found() -> None:
    """A target whose whole self-motion lies inside the box touches no face: the extreme-q3
    points find it."""
    q = np.array([[0.0, 0.2, 0.2]])
    target = CHAIN.tip(q)  # near full stretch: a small self-motion loop around q
    box = (np.array([-0.6, -0.6, -0.6]), np.array([0.6, 0.8, 0.8]))
    faces = any(
        CHAIN.locked_reach(target, j, b, *box)[0] for j in range(3) for b in (box[0][j], box[1][j])
    )
    assert not faces
    assert CHAIN.box_reach(target, *box)[0]


def _brute_share(chain: PlanarChain, targets: np.ndarray, joint: int, lo: float, hi: float):
    """Share of dense lock angles at which the remaining 2R reaches (elbow step 1.6e-3 rad moves
    the tip at most 2.6e-4 m from the nearest sample): distance from the free
    base joint against the distances a scan of the free elbow gives (forward kinematics)."""
    elbow = np.linspace(-PI, PI, 4001)
    z = targets[:, 0] + 1j * targets[:, 1]
    hits = []
    for theta in np.linspace(lo, hi, 201):
        if joint == 0:
            table = np.abs(L + L * np.exp(1j * elbow))
            radius = np.abs(z - L * np.exp(1j * theta))
        elif joint == 1:
            table = np.abs(L + L * np.exp(1j * theta) + L * np.exp(1j * (theta + elbow)))
            radius = np.abs(z)
        else:
            table = np.abs(L + L * np.exp(1j * elbow) + L * np.exp(1j * (elbow + theta)))
            radius = np.abs(z)
        hits.append(np.abs(radius[:, None] - table[None, :]).min(axis=1) <= 3e-4)
    return np.mean(hits, axis=0)


@pytest.mark.parametrize("joint", [0, 1, 2])
def test_shares_match_dense_lock_angles(joint: int) -> None:
    targets = grid(0.09)
    exact = CHAIN.shares(targets, *BOX)[:, joint]
    brute = _brute_share(CHAIN, targets, joint, BOX[0][joint], BOX[1][joint])
    assert np.abs(exact - brute).max() < 0.02
    assert 0.05 < exact.mean() < 0.95  # a test that could fail


def test_sampled_path_agrees_with_the_closed_form() -> None:
    """Limits a hair short of a full turn take the sampled path; it must agree."""
    eps = 1e-6
    cut = PlanarChain((L, L, L), (-PI + eps,) * 3, (PI - eps,) * 3)
    targets = grid(0.07)
    exact = CHAIN.shares(targets, *BOX)
    sampled = cut.shares(targets, *BOX)
    assert np.abs(exact - sampled).max() <= 2.0 / tw.LOCK_SAMPLES + 1e-9


def test_planar_chain_reads_the_registry_arm() -> None:
    from ftarm.arm.arm import load_arm

    arm = load_arm("planar_3r")
    chain = planar_chain(arm)
    assert chain.lengths == pytest.approx((L, L, L), abs=1e-9)
    q = np.random.default_rng(0).uniform(-3, 3, size=(5, 3))
    for qi, tip in zip(q, chain.tip(q), strict=True):
        assert tip == pytest.approx(arm.tip_pose(qi)[1][:2], abs=1e-9)
    with pytest.raises(InvalidInputError, match="3 revolute joints"):
        planar_chain(load_arm("planar_4r"))


def test_completion_probability_closed_form() -> None:
    """Target (l/2, 0), no artificial limits: joint 1's share is 1; joints 2 and 3 reach it while
    2l|cos(θ/2)| ∈ [l/2, 3l/2], a share of 2 (acos(1/4) - acos(3/4)) / π each."""
    target = np.array([[L / 2, 0.0]])
    p1, p2, p3 = 0.05, 0.2, 0.1
    result = CHAIN.evaluate(target, CHAIN.lower, CHAIN.upper)
    s = 2 * (math.acos(0.25) - math.acos(0.75)) / PI
    assert result.shares[0] == pytest.approx([1.0, s, s], abs=1e-9)
    expected = (
        (1 - p1) * (1 - p2) * (1 - p3)
        + p1 * (1 - p2) * (1 - p3)
        + s * (p2 * (1 - p1) * (1 - p3) + p3 * (1 - p1) * (1 - p2))
    )
    got = completion_probability(result.healthy, result.shares, (p1, p2, p3))
    assert got[0] == pytest.approx(expected, abs=1e-12)
    assert completion_probability([False], result.shares, (p1, p2, p3))[0] == 0.0


def test_bad_probabilities_and_fixed_ranges() -> None:
    names = ("joint1", "joint2", "joint3")
    assert check_probabilities({"joint2": 0.3}, names) == (0.0, 0.3, 0.0)
    with pytest.raises(InvalidInputError, match=r"\[0, 1\]"):
        check_probabilities({"joint2": 1.5}, names)
    with pytest.raises(InvalidInputError, match="sum"):
        check_probabilities({"joint1": 0.6, "joint2": 0.6}, names)
    assert check_probabilities({"joint1": 0.6, "joint2": 0.6}, names, failures=2)[0] == 0.6
    with pytest.raises(InvalidInputError, match="joint9"):
        check_probabilities({"joint9": 0.1}, names)
    targets = grid(0.2)
    with pytest.raises(LockRangeError, match="limits"):
        design_limits(CHAIN, targets, fixed={"joint2": (-4.0, 0.0)})
    with pytest.raises(InvalidInputError, match="no targets"):
        design_limits(CHAIN, np.zeros((0, 2)))


@pytest.mark.slow
def test_designed_limits_beat_none_and_report_their_own_area() -> None:
    targets = grid(0.04)
    design = design_limits(CHAIN, targets, cell=0.04**2, samples=60, polish=2, seed=1)
    assert design.area > 0.2
    again = CHAIN.evaluate(targets, design.lower, design.upper)
    assert int(again.tolerant.sum()) == design.tolerant
    assert design.healthy >= design.tolerant


def test_fixed_ranges_are_kept() -> None:
    design = design_limits(
        CHAIN, grid(0.08), cell=0.08**2, fixed={"joint1": (-0.5, 0.5)}, samples=30, polish=1
    )
    assert (design.lower[0], design.upper[0]) == (-0.5, 0.5)


@pytest.mark.slow
def test_probability_and_area_choose_different_limits() -> None:
    """With joint 3 far likelier to fail, the probability objective pays for its failure only."""
    targets = grid(0.05)
    probabilities = (0.0, 0.0, 0.5)
    area = design_limits(CHAIN, targets, cell=0.05**2, samples=80, polish=2, seed=0)
    prob = design_limits(
        CHAIN,
        targets,
        cell=0.05**2,
        objective="probability",
        probabilities=probabilities,
        samples=80,
        polish=2,
        seed=0,
    )
    score_area = completion_probability(
        *_hs(CHAIN.evaluate(targets, area.lower, area.upper)), probabilities
    ).mean()
    assert prob.probability > score_area + 0.01
    assert np.abs(np.subtract(area.lower, prob.lower)).max() > 0.1 or (
        np.abs(np.subtract(area.upper, prob.upper)).max() > 0.1
    )


def _hs(result: tw.ToleranceMap) -> tuple[np.ndarray, np.ndarray]:
    return result.healthy, result.shares
