"""Tests of ftarm.failure.clearance: null-space steps that gain clearance on the target."""

from __future__ import annotations

import numpy as np

from ftarm.arm.arm import SobolPoints, load_arm
from ftarm.arm.ik import Goals, IKSettings, solve_ik, tip_errors
from ftarm.cell.constraints import resolve
from ftarm.failure.clearance import gain_clearance, null_space_step


def test_a_null_space_step_keeps_the_task_and_the_locked_joint() -> None:
    rng = np.random.default_rng(2)
    J = rng.normal(size=(3, 7))
    G = rng.normal(size=(2, 7))
    dq = null_space_step(J, G, np.array([1e-3, 2e-3]), locked=3)
    assert dq[3] == 0.0
    J[:, 3] = 0.0
    np.testing.assert_allclose(J @ dq, 0.0, atol=1e-12)
    G[:, 3] = 0.0
    np.testing.assert_allclose(G @ dq, [1e-3, 2e-3], rtol=1e-3)  # the distances it lacks


def test_poses_too_close_to_the_cell_gain_clearance_on_the_target() -> None:
    """The Panda's elbow locked at -1.5 rad, a low target over the table: of the poses that
    reach it but are not clear by the clearance, some move clear in the null space, with the
    tip still on the target, the locked joint at its angle and the others within bounds."""
    arm = load_arm("panda", task="position")
    active = resolve(arm, None)
    ik = IKSettings(wrap=True)
    bounds = (active.lower, active.upper)
    Q0 = SobolPoints(arm.n, 0).draw(64, *bounds)
    lock = np.full(64, 3)
    Q0[:, 3] = -1.5
    goals = Goals.of(arm.task, np.tile([0.45, 0.1, 0.15], (64, 1)))
    sol = solve_ik(arm, goals, Q0, locked=lock, settings=ik, bounds=bounds)
    clear = np.array([active.passes(q) for q in sol.q])
    close = np.flatnonzero(sol.solved & ~clear)
    assert close.size >= 5
    ok, Q = gain_clearance(arm, active, goals.take(close), sol.q[close], lock[close], ik, bounds)
    assert ok.sum() >= 3
    _, ep, _ = tip_errors(arm, goals.take(close[ok]), Q[ok])
    assert np.all(ep <= ik.position_tolerance)
    assert np.all(Q[:, 3] == -1.5)
    assert all(active.passes(q) for q in Q[ok])
    assert np.all(Q[ok] >= active.lower - 1e-12) and np.all(Q[ok] <= active.upper + 1e-12)
    # a pose that is clear already stays as it is
    again, same = gain_clearance(
        arm, active, goals.take(close[ok]), Q[ok], lock[close[ok]], ik, bounds
    )
    assert again.all() and np.array_equal(same, Q[ok])
