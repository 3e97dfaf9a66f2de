r"""Gaining clearance without leaving the target: null-space steps of a reached pose.

A pose that puts the tip on the target but comes closer than the clearance to the cell (or to
the arm itself) is not yet a lost verdict: a redundant arm can often move away in the null
space of its task. Each step asks the pairs that are too close for the distance they lack,
:math:`\Delta d = d^\ast - d` (the clearance and a small margin), and moves

.. math::
    \Delta q = P G^\top (G P G^\top + \mu I)^{-1} \Delta d,
    \qquad P = I - J^+ J,

with :math:`G` the distance gradients of those pairs and :math:`J` the task Jacobian, the
locked joint's column zero in both (it never moves). The step is capped, kept within the
bounds, and the tip is put back on the target by inverse kinematics from it (the step is
first order, so it drifts a little). A pose is accepted only when the tip is within the
tolerance and every pair passes the clearance test, as any other witness.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.ik import Goals, IKSettings, solve_ik

#: Null-space steps tried per pose.
STEPS = 3

#: Distance asked beyond the clearance [m] (so that the pose lands clear of the test).
MARGIN = 2e-3

#: Largest null-space step (norm over the joints) [rad or m].
MAX_STEP = 0.3

#: Damping of the distance rows [m^2 per rad^2].
DAMPING = 1e-6


def null_space_step(
    J: NDArray[np.float64], G: NDArray[np.float64], lack: NDArray[np.float64], locked: int
) -> NDArray[np.float64]:
    """One step ``(n,)`` that adds ``lack (p,)`` [m] to the distances of the rows of
    ``G (p, n)`` to first order, in the null space of ``J (m, n)``, the locked joint fixed."""
    J = np.array(J, dtype=float, copy=True)
    G = np.array(G, dtype=float, copy=True)
    if locked >= 0:
        J[:, locked] = 0.0
        G[:, locked] = 0.0
    P = np.eye(J.shape[1]) - np.linalg.pinv(J) @ J
    GP = G @ P
    y = np.linalg.solve(GP @ G.T + DAMPING * np.eye(len(lack)), lack)
    dq = GP.T @ y
    norm = float(np.linalg.norm(dq))
    return dq * (MAX_STEP / norm) if norm > MAX_STEP else dq


def gain_clearance(
    arm: Any,
    active: Any,
    goals: Goals,
    Q: NDArray[np.float64],
    locked: NDArray[np.int64],
    settings: IKSettings,
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]],
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Move poses that reach their goals but fail the clearance until they pass.

    Args:
        arm: The arm.
        active: Its resolved constraints (with a clearance constraint).
        goals: One goal per pose.
        Q: Poses ``(B, n)`` on their goals [rad or m].
        locked: The locked joint of each ``(B,)`` (-1 for none).
        settings: Inverse-kinematics settings (for putting the tip back).
        bounds: ``(lower, upper)`` the free joints stay within [rad or m].

    Returns:
        ``(ok (B,), poses (B, n))``: which poses now reach their goals clear by the clearance.
    """
    check = active.clearance
    want = check.clearance + MARGIN
    lower, upper = bounds
    Q = np.array(Q, dtype=float, copy=True)
    ok = np.array([check.passes(q) for q in Q], dtype=bool)
    todo = np.flatnonzero(~ok)
    for _ in range(STEPS):
        moved = []
        for b in todo.tolist():
            d, G = check.model.distances(Q[b], within=want, gradients=True)
            near = np.flatnonzero(d < want)
            if near.size == 0:
                continue
            dq = null_space_step(arm.jacobian(Q[b]), G[near], want - d[near], int(locked[b]))
            f = int(locked[b])
            q = np.clip(Q[b] + dq, lower, upper)
            if f >= 0:
                q[f] = Q[b, f]  # exactly the lock angle
            Q[b] = q
            moved.append(b)
        if not moved:
            break
        idx = np.array(moved, dtype=np.int64)
        sol = solve_ik(
            arm, goals.take(idx), Q[idx], locked=locked[idx], settings=settings, bounds=bounds
        )
        Q[idx] = sol.q
        for k, b in enumerate(idx.tolist()):
            if sol.solved[k] and check.passes(Q[b]):
                ok[b] = True
        todo = idx[~ok[idx] & sol.solved]
        if todo.size == 0:
            break
    return ok, Q
