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
from ftarm.arm.identity import arm_identity
from ftarm.arm.ik import tip_errors
from ftarm.cell.constraints import ActiveConstraints, Constraints, resolve
from ftarm.exceptions import InvalidInputError, PathNotFollowedError
from ftarm.failure.plan import (
    Motion,
    PlanResult,
    PlanSettings,
    TipPath,
    measure_motion,
    start_on_path,
)

__all__ = ["plan_with_pink"]


def _measured(
    arm: Arm,
    name: str,
    path: TipPath,
    Q: NDArray[np.float64],
    cfg: PlanSettings,
    active: ActiveConstraints,
) -> Motion:
    """A motion pink computed, refused where it leaves the path, measured as ftarm's own."""
    _, ep, _ = tip_errors(arm, path.goals, Q)
    if float(ep.max()) > cfg.recovery_tolerance:
        k = int(np.argmax(ep))
        raise PathNotFollowedError(
            waypoint=k,
            waypoints=len(path.time),
            time=float(path.time[k]),
            target=tuple(float(v) for v in path.goals.values[k]),
            error=float(ep[k]),
        )
    return measure_motion(arm, name, path, Q, cfg, active)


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
    identity = arm_identity(arm)  # show --plan checks the tool, as for ftarm's own plans
    return PlanResult(
        info={**arm.info(), "tool": identity["tool"], "tool_on": identity["tool_on"]},
        path=path,
        start=start,
        settings=cfg,
        planned=_measured(arm, "planned", path, planned, cfg, active),
        minimum_norm=_measured(arm, "minimum_norm", path, plain, cfg, active),
        constraints=active.describe(),
    )
