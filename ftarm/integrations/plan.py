"""``ftarm plan --ik pink``: the plan's two motions computed by pink, measured as ftarm's.

The planned motion is pink following the path with :class:`ftarm.integrations.pink.
FaultToleranceTask` (:func:`ftarm.integrations.pink.follow_path`), the minimum-norm one pink
without it, from the same start at the same rate; both are then measured as
:func:`ftarm.failure.plan.plan_motion` measures its own: the worst case along the path, the
tracking error, the limit margin, and every joint failing at every failure time (the others
finishing the path by ftarm's inverse kinematics).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.arm.ik import tip_errors
from ftarm.cell.constraints import ActiveConstraints, Constraints, resolve, smallest_margin
from ftarm.exceptions import InvalidInputError, PathNotFollowedError
from ftarm.failure.plan import (
    Motion,
    PlanResult,
    PlanSettings,
    Recovery,
    TipPath,
    recover,
    start_on_path,
)
from ftarm.measures.locked import fault_tolerance

__all__ = ["plan_with_pink"]


def _recovery(
    arm: Arm, path: TipPath, Q: NDArray[np.float64], cfg: PlanSettings, active: ActiveConstraints
) -> Recovery:
    """Every joint locked at every failure time, as the plan injects failures."""
    N, n = Q.shape
    grid = np.round(np.linspace(0, N - 2, min(cfg.failure_times, N - 1)))
    index = np.unique(grid.astype(np.int64))
    joints, at = np.repeat(np.arange(n), len(index)), np.tile(index, n)
    motions = recover(arm, path, Q, joints, at, settings=cfg, bounds=(active.lower, active.upper))
    err, rot = np.zeros(len(joints)), np.zeros(len(joints))
    for p, k in enumerate(at):
        _, ep, eo = tip_errors(arm, path.goals.take(np.arange(k + 1, N)), motions[p, k + 1 :])
        err[p], rot[p] = float(ep.max()), float(eo.max())
    ok = (err <= cfg.recovery_tolerance) & (rot <= cfg.recovery_orientation_tolerance)
    if active.clearance is not None:
        for i in np.flatnonzero(ok).tolist():
            ok[i] = all(active.passes(q) for q in motions[i, int(at[i]) + 1 :])
    shape = (n, len(index))
    return Recovery(
        index=index,
        times=path.time[index],
        locked_at=Q[index].T.copy(),
        error=err.reshape(shape),
        orientation_error=rot.reshape(shape),
        recoverable=ok.reshape(shape),
    )


def _measured(
    arm: Arm,
    name: str,
    path: TipPath,
    Q: NDArray[np.float64],
    cfg: PlanSettings,
    active: ActiveConstraints,
) -> Motion:
    _, ep, eo = tip_errors(arm, path.goals, Q)
    if float(ep.max()) > cfg.recovery_tolerance:
        k = int(np.argmax(ep))
        raise PathNotFollowedError(
            waypoint=k,
            waypoints=len(path.time),
            time=float(path.time[k]),
            target=tuple(float(v) for v in path.goals.values[k]),
            error=float(ep[k]),
        )
    ft = fault_tolerance(arm.jacobians(Q, method="direct"), method="direct")
    clear = None if active.clearance is None else np.array([active.passes(q) for q in Q])
    return Motion(
        name,
        Q,
        ep,
        eo,
        np.asarray(ft.worst_case, dtype=float),
        np.argmin(ft.locked_sigma_min, axis=-1),
        np.array([smallest_margin(arm, q) or 0.0 for q in Q]),
        clear,
        _recovery(arm, path, Q, cfg, active),
    )


def plan_with_pink(
    arm: Arm,
    path: TipPath,
    q0: ArrayLike,
    *,
    settings: PlanSettings | None = None,
    constraints: Constraints | None = None,
    start: str = "given",
) -> PlanResult:
    """The plan of :func:`ftarm.failure.plan.plan_motion`, its motions computed by pink.

    Args:
        arm: The arm (a position or pose task).
        path: The tip path.
        q0: The start pose [rad or m] (first moved onto the path's first waypoint).
        settings: The plan's settings (its failure times and recovery tolerances).
        constraints: The joint bounds pink keeps (limit margins); collisions are checked, not
            avoided.
        start: How ``q0`` was chosen, for the report.

    Returns:
        The :class:`~ftarm.failure.plan.PlanResult` (``planned``: pink with the task).

    Raises:
        MissingExtraError: without pink.
        PathNotFollowedError: where a motion leaves the path by more than the recovery
            tolerance.
    """
    from ftarm.integrations.pink import follow_path

    cfg = PlanSettings() if settings is None else settings
    if path.goals.task != arm.task:
        raise InvalidInputError(
            f"the path's goals are in task {path.goals.task.name}, the arm's task is "
            f"{arm.task.name}"
        )
    active = resolve(arm, constraints)
    q_start = start_on_path(arm, path, arm.check_q(q0), settings=cfg, active=active)
    bounds = (active.lower, active.upper)
    planned = follow_path(arm, path, q_start, bounds=bounds)
    plain = follow_path(arm, path, q_start, cost=None, bounds=bounds)
    return PlanResult(
        info=arm.info(),
        path=path,
        start=start,
        settings=cfg,
        planned=_measured(arm, "planned", path, planned, cfg, active),
        minimum_norm=_measured(arm, "minimum_norm", path, plain, cfg, active),
        constraints=active.describe(),
    )
