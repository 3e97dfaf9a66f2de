r"""The measure the IK integrations raise: a smooth lower bound of the worst case.

The worst case is :math:`w = \min_f {}^f\sigma_m` (joint f locked, :mod:`ftarm.measures`), in
the task space of :mod:`ftarm.arm.tasks` (linear rows divided by ``L``). It is not smooth
where the critical joint changes, which is where a motion that raises it sits. The
integrations raise instead the soft minimum of :math:`h_f = \log {}^f\sigma_m^2` of ftarm's
smoothed objective (:mod:`ftarm.measures.maxmin`, its first term, :math:`\beta = 30`),

.. math::  s = \exp\Big(-\tfrac{1}{2\beta}\log\sum_f e^{-\beta h_f}\Big)
             = \Big(\sum_f {}^f\sigma_m^{-2\beta}\Big)^{-1/2\beta},

which is smooth, in the task's units, and a lower bound: :math:`w\,S^{-1/2\beta} \le s \le w`
(within 3.3 % for the 7 joints of a Panda). Without the index's :math:`\sigma_1` term it
raises the worst case itself, not only its share of the largest singular value. Its gradient
is :math:`\partial s/\partial q = \sum_f (s / {}^f\sigma_m)^{2\beta+1}\,
\partial\,{}^f\sigma_m/\partial q`, with ftarm's analytic
:func:`~ftarm.measures.gradients.locked_sigma_gradients` and the chain's Jacobian derivatives
(:func:`~ftarm.measures.kinematics.spatial_jacobian_derivatives`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.tasks import TaskSpace, resolve_task
from ftarm.exceptions import InvalidInputError, ModelError
from ftarm.integrations.chain import ArmColumns, check_joint_names
from ftarm.measures.gradients import locked_sigma_gradients
from ftarm.measures.kinematics import spatial_jacobian_derivatives
from ftarm.measures.locked import fault_tolerance, ideal_worst_case
from ftarm.measures.maxmin import BETAS

#: The smoothing :math:`\beta` [1/log unit]: the first level of ftarm's continuation.
SMOOTHING = BETAS[0]


@dataclass(frozen=True)
class SmoothedWorstCase:
    r"""The smoothed worst case at one pose, and its gradient.

    Attributes:
        value: The smooth lower bound ``s`` of the worst case (the task's units, unitless).
        worst_case: The worst case ``w`` itself, ``s <= w``.
        locked: Each joint's locked dexterity :math:`{}^f\sigma_m` ``(n,)``.
        gradient: ``ds/dq`` per arm joint ``(n,)`` [per rad or m].
        locked_gradients: Row f is :math:`\partial\,{}^f\sigma_m/\partial q` ``(n, n)``
            [per rad or m] (0 where that locked Jacobian is singular).
    """

    value: float
    worst_case: float
    locked: NDArray[np.float64]
    gradient: NDArray[np.float64]
    locked_gradients: NDArray[np.float64]


def smoothed_worst_case(
    spatial: NDArray[np.float64],
    prismatic: NDArray[np.bool_],
    task: TaskSpace,
    beta: float = SMOOTHING,
) -> SmoothedWorstCase:
    """The smoothed worst case of a serial chain from its spatial Jacobian.

    Args:
        spatial: The tip's Jacobian ``(6, n)`` in world axes at the tip point (Pinocchio's
            ``LOCAL_WORLD_ALIGNED``, MuJoCo's ``mj_jacSite``), columns in chain order.
        prismatic: Which of the ``n`` joints are prismatic.
        task: The task space (its rows and its length ``L``).
        beta: The smoothing :math:`\\beta` [1/log unit].

    Returns:
        The :class:`SmoothedWorstCase` (value and gradient 0 where a locked Jacobian is
        singular: the measure has no gradient there).
    """
    J = task.apply(spatial, prismatic)
    dJ = task.apply(spatial_jacobian_derivatives(spatial), prismatic)
    ft = fault_tolerance(J)
    sigma = np.asarray(ft.locked_sigma_min, dtype=float)
    low = float(sigma.min())
    n = spatial.shape[1]
    grads = locked_sigma_gradients(J, dJ, ft)  # (n, n): row f is d sigma_f / dq
    if not low > 0:
        return SmoothedWorstCase(0.0, max(low, 0.0), sigma, np.zeros(n), grads)
    p = 2.0 * beta
    a = -p * np.log(sigma)
    amax = float(a.max())
    log_s = -(amax + math.log(float(np.exp(a - amax).sum()))) / p
    weights = np.exp((p + 1.0) * (log_s - np.log(sigma)))
    return SmoothedWorstCase(math.exp(log_s), low, sigma, np.asarray(weights @ grads), grads)


class ArmMeasure:
    """The smoothed worst case of an arm inside an IK library's model (pink's or mink's).

    The settings are checked here, once for both libraries; a subclass says how to find the
    arm in its model (:meth:`find`), which state keys a configuration (:meth:`key`) and how
    to read the tip's Jacobian (:meth:`spatial`).

    Args:
        tip: The tip's name (a frame, a site or a body).
        joints: The arm's joint names (default: every joint on the chain to the tip).
        task: ftarm's task space (``"pose"``, ``"position"``, ..., or a row list).
        length: The task's characteristic length ``L`` [m].

    Raises:
        InvalidInputError: for a bad task, length or joint list.
    """

    def __init__(
        self,
        tip: str,
        *,
        joints: Sequence[str] | None = None,
        task: str = "pose",
        length: float = 0.5,
    ) -> None:
        self.tip = tip
        self.joints = check_joint_names(joints)
        self.task = resolve_task(task, length)
        self._arm: tuple[int, ArmColumns] | None = None
        self._last: tuple[int, bytes, SmoothedWorstCase] | None = None

    def find(self, model: Any) -> ArmColumns:
        """The arm's columns in ``model`` (a subclass reads its library's model)."""
        raise NotImplementedError

    def key(self, configuration: Any) -> NDArray[np.float64]:
        """The configuration's joint positions, which key the cached value."""
        raise NotImplementedError

    def spatial(self, configuration: Any, arm: ArmColumns) -> NDArray[np.float64]:
        """The tip's ``(6, nv)`` Jacobian in world axes at the tip point."""
        raise NotImplementedError

    def columns(self, model: Any) -> ArmColumns:
        """The arm in ``model`` (found once per model).

        Raises:
            FrameNotFoundError, JointNotFoundError, ModelError: for a model without the arm.
        """
        if self._arm is None or self._arm[0] != id(model):
            arm = self.find(model)
            if len(arm.joints) <= self.task.m:
                raise ModelError(
                    f"{len(arm.joints)} joints move {self.tip!r}: a task of {self.task.m} rows "
                    "needs more joints than rows to survive a failure",
                    parameter="joints",
                )
            self._arm = (id(model), arm)
        return self._arm[1]

    def __call__(self, configuration: Any) -> SmoothedWorstCase:
        """The smoothed worst case at the configuration (its kinematics as the library left
        them)."""
        model = configuration.model
        key = np.asarray(self.key(configuration), dtype=float).tobytes()
        if self._last is not None and self._last[:2] == (id(model), key):
            return self._last[2]
        arm = self.columns(model)
        J = np.asarray(self.spatial(configuration, arm))
        value = smoothed_worst_case(J[:, arm.columns], arm.prismatic, self.task)
        self._last = (id(model), key, value)
        return value

    def ideal(self, model: Any) -> float:
        """The largest worst case any arm with these joints and this task can have."""
        return ideal_worst_case(self.task.m, len(self.columns(model).joints))

    def gradient_row(self, configuration: Any) -> NDArray[np.float64]:
        """``ds/dq`` as a row ``(1, nv)`` of the model's tangent space."""
        return self.columns(configuration.model).embed(self(configuration).gradient)


class TaskTerms:
    """The fault-tolerance task's error and Jacobian, for pink's and mink's ``Task``.

    Mixed in before the library's base class (``class FaultToleranceTask(TaskTerms, Task)``),
    on a class that sets ``self.measure``.
    """

    measure: ArmMeasure

    def compute_error(self, configuration: Any) -> NDArray[np.float64]:
        """:math:`e = w^* - s(q)`, shape ``(1,)`` (unitless)."""
        value = self.measure(configuration).value
        return np.array([self.measure.ideal(configuration.model) - value])

    def compute_jacobian(self, configuration: Any) -> NDArray[np.float64]:
        """:math:`-\\partial s / \\partial q`, shape ``(1, nv)`` [per rad or m]."""
        return -self.measure.gradient_row(configuration)


class BarrierTerms:
    r"""The fault-tolerance barrier's values and Jacobian, for pink's ``Barrier`` and mink's
    ``Limit`` (mixed in as :class:`TaskTerms`, on a class that sets ``measure`` and
    ``floor``).

    One row per arm joint, :math:`h_f = {}^f\sigma_m(q) - w_0`: all of them non-negative is the
    worst case itself at or above the floor (no smoothing). One row per joint rather than one
    on the smoothed bound :math:`s`, because a step's linear prediction of :math:`s` blends the
    near-critical joints' gradients: near a locked-joint singularity it is not the prediction
    of the joint about to reach zero, and a first-order barrier on it steps over the floor
    (on the README's circle it fell below a floor of 0.001 at 100, 200, 201 and 400 waypoints,
    measured densely: 0.000015 to 0.0004; with one row per joint it holds at every rate,
    0.00117, ``scripts/bench/bench_pink_circle.py``).
    """

    measure: ArmMeasure
    floor: float

    def compute_barrier(self, configuration: Any) -> NDArray[np.float64]:
        r""":math:`h_f = {}^f\sigma_m - w_0`, shape ``(n,)`` (unitless), ``n`` arm joints."""
        return np.asarray(self.measure(configuration).locked - self.floor, dtype=float)

    def check_start(self, configuration: Any) -> None:
        """Refuse a first QP whose configuration is below the floor (the QP cannot keep what
        does not hold at the start: pink raised its generic ``NoSolutionFound`` and mink went
        on below the floor); later ones are not checked (a first-order step may end a little
        below, and the barrier then pushes back).

        Raises:
            InvalidInputError: naming the start's worst case and the floor.
        """
        if getattr(self, "_started", False):
            return
        h = self.compute_barrier(configuration)
        if h.size and float(h.min()) < 0.0:
            raise InvalidInputError(
                f"the worst case at the start, {float(h.min()) + self.floor:.4g}, is below the "
                f"barrier's floor {self.floor:g}: start from a pose above the floor or lower it",
                parameter="floor",
            )
        self._started = True

    def compute_jacobian(self, configuration: Any) -> NDArray[np.float64]:
        r""":math:`\partial h_f / \partial q`, shape ``(n, nv)`` [per rad or m]."""
        arm = self.measure.columns(configuration.model)
        rows = np.zeros((len(arm.joints), arm.nv))
        rows[:, arm.columns] = self.measure(configuration).locked_gradients
        return rows
