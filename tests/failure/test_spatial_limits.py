"""Tests of the spatial design's probability score: the share of each joint's range that the
union of a target's stranding intervals leaves free, and P(complete | t) from it, against a
brute-force count of lock angles sampled uniformly in each range."""

from __future__ import annotations

import numpy as np
import pytest

from ftarm.failure.spatial_limits import Strandings, box_completion


def brute_force(intervals, T: int, n: int, lo, hi, samples: int = 20_000, seed: int = 0):
    """Shares ``(T, n)``: the fraction of lock angles drawn uniformly in ``[lo_j, hi_j]`` that no
    interval of (target, joint) holds."""
    rng = np.random.default_rng(seed)
    shares = np.ones((T, n))
    for j in range(n):
        theta = rng.uniform(lo[j], hi[j], samples)
        for t in range(T):
            hit = np.zeros(samples, dtype=bool)
            for tt, jj, a, b in intervals:
                if tt == t and jj == j:
                    hit |= (theta >= a) & (theta <= b)
            shares[t, j] = 1.0 - hit.mean()
    return shares


def formula(healthy, shares, p):
    """P(complete | t) = P(no failure) + sum_i P(only i fails) s_i(t), written out."""
    p = np.asarray(p)
    out = np.zeros(len(healthy))
    for t in range(len(healthy)):
        if not healthy[t]:
            continue
        value = np.prod(1 - p)
        for i in range(len(p)):
            value += p[i] * np.prod([1 - p[k] for k in range(len(p)) if k != i]) * shares[t, i]
        out[t] = value
    return out


def random_intervals(T: int, n: int, seed: int):
    """Overlapping intervals in [-3, 3], as sweeps pooled over a design give them."""
    rng = np.random.default_rng(seed)
    out = []
    for t in range(T):
        for j in range(n):
            for _ in range(rng.integers(0, 4)):
                a = rng.uniform(-3, 3)
                out.append((t, j, a, min(3.0, a + rng.uniform(0.0, 1.5))))
    rng.shuffle(out)
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shares_and_probability_match_sampled_lock_angles(seed: int) -> None:
    T, n = 6, 4
    intervals = random_intervals(T, n, seed)
    st = Strandings.of(T, n, *zip(*intervals, strict=True))
    lo = np.array([-2.0, -1.0, 0.5, -3.0])
    hi = np.array([1.5, 2.5, 0.9, 3.0])
    want = brute_force(intervals, T, n, lo, hi)
    got = st.shares(lo, hi)
    assert got == pytest.approx(want, abs=0.02)
    healthy = np.array([True, True, False, True, True, True])
    p = [0.3, 0.05, 0.1, 0.2]
    values = box_completion(st, healthy, lo, hi, p)
    assert values == pytest.approx(formula(healthy, want, p), abs=0.01)
    assert values[2] == 0.0  # not reached inside the box: 0
    # clear: exactly the targets whose every share is 1 (no interval meets the open ranges)
    assert np.array_equal(st.clear(lo, hi), np.all(got == 1.0, axis=1))


def test_overlapping_intervals_are_counted_once() -> None:
    # joint 0 of target 0: [0, 1] and [0.5, 2] cover 2 of the range [0, 4]; [3, 9] clips to 1
    st = Strandings.of(
        2, 2, [0, 0, 0, 1], [0, 0, 0, 1], [0.5, 0.0, 3.0, -1.0], [2.0, 1.0, 9.0, 0.0]
    )
    shares = st.shares(np.array([0.0, -2.0]), np.array([4.0, 2.0]))
    assert shares[0] == pytest.approx([0.25, 1.0])
    assert shares[1] == pytest.approx([1.0, 0.75])


def test_a_range_of_width_zero_is_held_or_free() -> None:
    st = Strandings.of(2, 1, [0], [0], [0.2], [0.6])
    lo = hi = np.array([0.4])
    assert st.shares(lo, hi)[:, 0] == pytest.approx([0.0, 1.0])
    assert Strandings.of(1, 2, [], [], [], []).shares(np.zeros(2), np.ones(2)) == pytest.approx(
        np.ones((1, 2))
    )


@pytest.mark.slow
def test_the_score_of_a_real_survey_matches_sampled_lock_angles() -> None:
    """The intervals of a reach sweep of the Panda, a box inside its limits: the shares, and
    P(complete) with the elbow likeliest to fail, against lock angles drawn in the box."""
    from ftarm.arm.arm import load_arm
    from ftarm.failure.reach import ReachSettings, reach_targets

    arm = load_arm("panda").with_task("position")
    targets = np.array([[0.45, 0.0, 0.35], [0.7, 0.1, 0.3], [0.3, -0.2, 0.6]])
    result = reach_targets(arm, targets, settings=ReachSettings(angles=6, bisections=2, starts=8))
    intervals = [
        (t, j.joint, a, b)
        for t, target in enumerate(result.targets)
        for j in target.joints
        for a, b in j.intervals
    ]
    assert intervals  # the sweep strands something, so the box's shares are not all 1
    st = Strandings.of(len(targets), arm.n, *zip(*intervals, strict=True))
    lo = np.array([r.lower for r in result.ranges]) * 0.6 + 0.1
    hi = np.array([r.upper for r in result.ranges]) * 0.6 + 0.1
    want = brute_force(intervals, len(targets), arm.n, lo, hi)
    assert st.shares(lo, hi) == pytest.approx(want, abs=0.02)
    p = [0.01, 0.01, 0.01, 0.5, 0.01, 0.01, 0.01]
    healthy = np.array([t.reachable for t in result.targets])
    got = box_completion(st, healthy, lo, hi, p)
    assert got == pytest.approx(formula(healthy, want, p), abs=0.01)
