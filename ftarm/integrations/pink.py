r"""Fault tolerance as a pink task and a pink barrier (``pip install "ftarm[pink]"``).

:class:`FaultToleranceTask` is a cost that raises the smoothed worst case :math:`s(q)` of
:mod:`ftarm.integrations.measure` (a smooth lower bound of the worst case, in ftarm's task
space); :class:`FaultToleranceBarrier` keeps the worst case itself above a floor (one row
per locked joint). Both plug into ``pink.solve_ik(configuration, tasks, dt, solver=...,
barriers=...)`` as pink's own tasks and barriers do. They work on the configuration's model:
the arm's joints are found by name (default: every joint on the chain from the root to the
tip), the other joints are left alone (their columns are zero). A wrong model (a tip or a
joint that is not in it, a floating base with no joints named) raises an
:class:`~ftarm.exceptions.ModelError` from the first solve, before the configuration changes.

Example (``tests/integrations/test_pink.py`` runs it; the module needs the extra, so it is
not a doctest)::

    import numpy as np, pinocchio as pin, pink
    from ftarm.arm.registry import get_spec
    from ftarm.integrations.pink import FaultToleranceTask
    model = pin.buildModelFromUrdf(str(get_spec("panda").urdf))
    q = np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.8, 0.5, 0.0, 0.0])
    configuration = pink.Configuration(model, model.createData(), q)
    hold = pink.FrameTask("panda_hand_tcp", position_cost=1.0, orientation_cost=1.0)
    hold.set_target_from_configuration(configuration)
    ft = FaultToleranceTask("panda_hand_tcp", cost=0.01)
    before = ft.measure(configuration).worst_case
    for _ in range(100):
        v = pink.solve_ik(configuration, [hold, ft], 0.01, solver="daqp")
        configuration.integrate_inplace(v, 0.01)
    assert ft.measure(configuration).worst_case > before
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.exceptions import InvalidInputError
from ftarm.failure.plan import TipPath
from ftarm.integrations.chain import ArmColumns, check_floor, pinocchio_columns, positive
from ftarm.integrations.extras import require
from ftarm.integrations.measure import ArmMeasure, BarrierTerms, TaskTerms

require("pink", "pink")
import pinocchio as pin  # noqa: E402  (pink brings it)
from pink import Configuration, solve_ik  # noqa: E402
from pink.barriers import Barrier  # noqa: E402
from pink.tasks import DampingTask, FrameTask, Task  # noqa: E402

__all__ = [
    "DAMPING_COST",
    "FAULT_TOLERANCE_COST",
    "STEP",
    "TRACKING_COST",
    "FaultToleranceBarrier",
    "FaultToleranceTask",
    "PinkMeasure",
    "follow_path",
]

#: What :func:`follow_path` (and ``ftarm plan --ik pink``) weighs: the tip tracking [cost per
#: m or rad], pink's damping task [cost per rad or m] and the fault-tolerance task [cost].
TRACKING_COST = 10.0
DAMPING_COST = 0.1
FAULT_TOLERANCE_COST = 0.01

#: The longest pink step of :func:`follow_path` [s]: a waypoint further apart takes several.
STEP = 0.06


class PinkMeasure(ArmMeasure):
    """The smoothed worst case of the arm in a pink configuration's model.

    Constructed as :class:`~ftarm.integrations.measure.ArmMeasure` (the same arguments,
    checked there).
    """

    def find(self, model: Any) -> ArmColumns:
        """The arm in a ``pin.Model`` (:func:`~ftarm.integrations.chain.pinocchio_columns`)."""
        return pinocchio_columns(model, self.tip, self.joints)

    def key(self, configuration: Any) -> NDArray[np.float64]:
        """``configuration.q``."""
        return np.asarray(configuration.q)

    def spatial(self, configuration: Any, arm: ArmColumns) -> NDArray[np.float64]:
        """Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian of the tip."""
        model, data = configuration.model, configuration.data
        return np.asarray(pin.getFrameJacobian(model, data, arm.tip_id, pin.LOCAL_WORLD_ALIGNED))


class FaultToleranceTask(TaskTerms, Task):
    r"""A pink task that raises the smoothed worst case :math:`s(q)` of the arm.

    Its error is the gap to the ideal worst case :math:`w^*` of the arm's size
    (:func:`~ftarm.measures.locked.ideal_worst_case`), :math:`e(q) = w^* - s(q) \ge 0`, and
    its Jacobian :math:`-\partial s/\partial q`: pink's first-order task dynamics
    :math:`J \Delta q = -\alpha e` ask each step to close the gap, and the cost says how much
    that weighs against the other tasks. With a tracking task weighing more, the arm follows
    the tip target and spends its redundancy on the worst case.

    Args:
        tip: The tip frame's name.
        joints: The arm's joint names (default: the chain from the root to the tip).
        task: ftarm's task space of the measure.
        length: The task's characteristic length ``L`` [m].
        cost: The task's weight [cost] per unit of worst case (unitless).

    Raises:
        InvalidInputError: for a bad task, length, joint list or cost.
    """

    def __init__(
        self,
        tip: str,
        *,
        joints: Sequence[str] | None = None,
        task: str = "pose",
        length: float = 0.5,
        cost: float = 1.0,
    ) -> None:
        super().__init__(cost=positive(cost, "cost"))
        self.measure = PinkMeasure(tip, joints=joints, task=task, length=length)

    def __repr__(self) -> str:
        m = self.measure
        return (
            f"FaultToleranceTask(tip={m.tip!r}, joints={m.joints}, task={m.task.name!r}, "
            f"length={m.task.length}, cost={self.cost})"
        )


class FaultToleranceBarrier(BarrierTerms, Barrier):
    r"""A pink barrier that keeps the worst case above a floor.

    One row per arm joint f, :math:`h_f(q) = {}^f\sigma_m(q) - w_0` with :math:`w_0` the floor
    (:class:`~ftarm.integrations.measure.BarrierTerms`); pink keeps
    :math:`\dot h_f + \gamma h_f \ge 0` (:math:`\gamma` the gain), so every :math:`h_f`, and
    so the worst case :math:`\min_f {}^f\sigma_m - w_0`, stays non-negative when it starts so
    (up to pink's first-order steps). A barrier is a hard constraint and the tasks are costs:
    where the path cannot be followed above the floor, pink keeps the floor and leaves the path.

    Args:
        tip: The tip frame's name.
        floor: The worst case to stay above (unitless, the task's units).
        joints: The arm's joint names (default: the chain from the root to the tip).
        task: ftarm's task space of the measure.
        length: The task's characteristic length ``L`` [m].
        gain: :math:`\gamma` [1/s].

    Raises:
        InvalidInputError: for a bad floor, task, length, joint list or gain.
    """

    def __init__(
        self,
        tip: str,
        floor: float,
        *,
        joints: Sequence[str] | None = None,
        task: str = "pose",
        length: float = 0.5,
        gain: float = 1.0,
    ) -> None:
        rows = 1 if joints is None else max(1, len(joints))
        super().__init__(dim=rows, gain=positive(gain, "gain"))
        self.floor = check_floor(floor)
        self.measure = PinkMeasure(tip, joints=joints, task=task, length=length)

    def _fit(self, rows: int) -> None:
        """One barrier row per arm joint: pink reads ``dim`` and ``gain`` per row, and the
        joint count is known once the model is."""
        if rows != self.dim:
            self.gain: NDArray[np.float64] = np.full(rows, float(self.gain[0]))
            self.safe_displacement = np.zeros(rows)
            self.dim: int = rows

    def compute_barrier(self, configuration: Any) -> NDArray[np.float64]:
        r""":math:`h_f = {}^f\sigma_m - w_0`, shape ``(n,)``, ``n`` arm joints."""
        h = BarrierTerms.compute_barrier(self, configuration)
        self._fit(len(h))
        return h

    def compute_jacobian(self, configuration: Any) -> NDArray[np.float64]:
        r""":math:`\partial h_f / \partial q`, shape ``(n, nv)`` [per rad or m]."""
        rows = BarrierTerms.compute_jacobian(self, configuration)
        self._fit(len(rows))
        return rows

    def compute_qp_inequalities(
        self, configuration: Any, dt: float = 1e-3
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """pink's barrier inequalities, after the first solve's check of the start.

        Raises:
            InvalidInputError: at the first solve, from a configuration below the floor
                (:meth:`~ftarm.integrations.measure.BarrierTerms.check_start`).
        """
        self.check_start(configuration)
        return super().compute_qp_inequalities(configuration, dt)

    def __repr__(self) -> str:
        m = self.measure
        return (
            f"FaultToleranceBarrier(tip={m.tip!r}, floor={self.floor}, joints={m.joints}, "
            f"task={m.task.name!r}, length={m.task.length}, gain={float(self.gain[0])})"
        )


def _tracking(arm: Arm) -> tuple[float, float]:
    """Position and orientation costs of the tip task of an arm's task space."""
    linear = sum(1 for i in arm.task.rows if i < 3)
    angular = len(arm.task.rows) - linear
    if linear != 3 or angular not in (0, 3):
        raise InvalidInputError(
            f"following a path with pink needs a position or pose task, not {arm.task.name!r}",
            parameter="task",
        )
    return TRACKING_COST, TRACKING_COST if angular else 0.0


def follow_path(
    arm: Arm,
    path: TipPath,
    q0: ArrayLike,
    *,
    cost: float | None = FAULT_TOLERANCE_COST,
    floor: float | None = None,
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    solver: str = "daqp",
) -> NDArray[np.float64]:
    """Follow a tip path with pink from ``q0``, with or without the fault-tolerance task.

    At each waypoint pink takes steps of at most :data:`STEP` seconds towards the goal
    (interpolated between waypoints), with a tip task (:data:`TRACKING_COST`), a damping task
    (:data:`DAMPING_COST`, the minimum-norm motion alone) and, unless ``cost`` is ``None``, a
    :class:`FaultToleranceTask` of that cost in the arm's task space. Pink keeps the joints
    within ``bounds`` and the model's velocity limits and, with ``floor``, the worst case above
    that floor as far as its first-order steps can (a :class:`FaultToleranceBarrier`, which
    leaves the path where the path cannot be followed above the floor).

    Args:
        arm: The arm (its Pinocchio model, tip and task space).
        path: The tip path (:func:`ftarm.failure.plan.circle_path`, ...).
        q0: The start [rad or m], one value per arm joint.
        cost: The fault-tolerance task's cost, or ``None`` for none.
        floor: The floor of a :class:`FaultToleranceBarrier` (gain 1), or ``None`` for none.
        bounds: Joint bounds ``(lower, upper)`` [rad or m] (default: the joint limits).
        solver: The QP solver pink calls (a name of ``qpsolvers.available_solvers``).

    Returns:
        The configurations at the waypoints ``(N, n)`` [rad or m], the first one ``q0``.

    Raises:
        InvalidInputError: for a task without three linear rows, or partial angular ones.
    """
    position_cost, orientation_cost = _tracking(arm)
    model = pin.Model(arm.kin.model)
    lower, upper = (arm.kin.lower, arm.kin.upper) if bounds is None else bounds
    for value, low, high in zip(arm.joint_names, lower, upper, strict=True):
        joint = model.joints[model.getJointId(value)]
        if joint.nq == 1:
            model.lowerPositionLimit[joint.idx_q] = low
            model.upperPositionLimit[joint.idx_q] = high
    configuration = Configuration(model, model.createData(), arm.to_pinocchio(arm.check_q(q0)))
    track = FrameTask(arm.tip, position_cost=position_cost, orientation_cost=orientation_cost)
    tasks: list[Task] = [track, DampingTask(cost=DAMPING_COST)]
    if cost is not None:
        tasks.append(
            FaultToleranceTask(
                arm.tip, joints=arm.joint_names, task=arm.task.name, length=arm.length, cost=cost
            )
        )
    barriers: list[Barrier] = []
    if floor is not None:
        barriers.append(
            FaultToleranceBarrier(
                arm.tip, floor, joints=arm.joint_names, task=arm.task.name, length=arm.length
            )
        )
    values, times = path.goals.values, path.time
    Q = np.empty((len(times), arm.n))
    Q[0] = arm.q_from_pinocchio(configuration.q)
    for k in range(1, len(times)):
        span = float(times[k] - times[k - 1])
        steps = max(1, math.ceil(span / STEP - 1e-9))
        for i in range(1, steps + 1):
            goal = values[k - 1] + (values[k] - values[k - 1]) * (i / steps)
            rotation = pin.rpy.rpyToMatrix(*goal[3:]) if len(goal) == 6 else np.eye(3)
            track.set_target(pin.SE3(rotation, np.asarray(goal[:3], dtype=float)))
            v = solve_ik(configuration, tasks, span / steps, solver=solver, barriers=barriers)
            configuration.integrate_inplace(v, span / steps)
        Q[k] = arm.q_from_pinocchio(configuration.q)
    return Q
