r"""Objectives of the pose search: what the search maximises the minimum of, over failures.

Each objective gives, for every locked subset ``f``, a value :math:`g_f(q)`; the search
maximises :math:`\min_f g_f(q)`. An objective is one class with three methods:

- :meth:`Objective.values`: the per-subset values from the measures of a batch of poses (the
  global stage of the search ranks millions of poses with it);
- :meth:`Objective.values_and_gradients`: the values at one pose and their gradients with
  respect to the joints (the local stage);
- :meth:`Objective.confirm`: the values recomputed from scratch, with one SVD per subset (the
  search's result reports both).

The search and the map call them through :meth:`Objective.values_at`,
:meth:`Objective.values_and_gradients_at` and :meth:`Objective.confirm_at`, which also pass the
poses: an objective that needs more of the arm than its Jacobians at a pose (the inertia
matrix of :class:`FreeSwinging`) overrides those; the others inherit them.

A new objective (clearance-aware, two failures at once, ...) is a new class here, registered
in :data:`OBJECTIVE_TYPES`; the search has no ``if`` on objective names.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ftarm.defaults import OBJECTIVES, ObjectiveName
from ftarm.exceptions import InvalidInputError
from ftarm.measures.capacity import slowed_inradii, slowed_inradii_gradients, zonotope_inradius
from ftarm.measures.free_swinging import free_swinging_sigma_min, scaled_inertia
from ftarm.measures.gradients import (
    locked_sigma_gradients,
    relative_manipulability_gradients,
    sigma_max_gradient,
)
from ftarm.measures.locked import ZERO_RTOL, FaultTolerance, locked_svd

__all__ = [
    "OBJECTIVE_TYPES",
    "FreeSwinging",
    "Index",
    "Objective",
    "ObjectiveName",
    "RelativeManipulability",
    "SlowedJoint",
    "VelocityCapacity",
    "WorstCase",
    "get_objective",
]

Array = NDArray[np.float64]


class Objective(ABC):
    """The quantity whose minimum over locked subsets the pose search maximises."""

    #: The name the command line and the JSON use (with its value: ``slowed:0.5``).
    name: str

    #: Whether the objective is only defined for one failure at a time.
    single_failure_only: ClassVar[bool] = False

    #: The unit of its values.
    unit: str = "unitless"

    #: Whether it measures the whole task, so that it is 0 wherever the task's locked
    #: dexterity is (a structural zero, no redundancy): the search then need not run.
    whole_task: bool = True

    @classmethod
    def for_arm(cls, arm: Any) -> Objective:
        """The objective for an arm (objectives that need the arm's data override this)."""
        del arm
        return cls()

    @abstractmethod
    def values(self, ft: FaultTolerance) -> Array:
        """Per-subset values, shape ``(..., S)``, from measures of any batch shape (unitless)."""

    def values_of(self, J: Array, ft: FaultTolerance) -> Array:
        """Per-subset values from the task Jacobians ``(..., m, n)`` and their measures (the
        default: from the measures alone)."""
        del J
        return self.values(ft)

    @abstractmethod
    def values_and_gradients(self, J: Array, dJ: Array, ft: FaultTolerance) -> tuple[Array, Array]:
        """Values ``(S,)`` at one pose and their gradients ``(S, n)`` [per rad or m].

        Args:
            J: Task Jacobian ``(m, n)``.
            dJ: Its derivatives ``(n, m, n)``, ``dJ[j] = dJ/dq_j``.
            ft: ``fault_tolerance(J, k)`` (unbatched).
        """

    @abstractmethod
    def confirm(self, J: Array, ft: FaultTolerance) -> Array:
        """The values ``(S,)`` at one pose recomputed from scratch (one SVD per subset)."""

    def values_at(self, Q: Array, J: Array, ft: FaultTolerance) -> Array:
        """Per-subset values ``(..., S)`` at poses ``Q (..., n)`` [rad or m] whose task Jacobians
        are ``J (..., m, n)`` (the default: :meth:`values_of`, the poses unused)."""
        del Q
        return self.values_of(J, ft)

    def values_and_gradients_at(
        self, q: Array, J: Array, dJ: Array, ft: FaultTolerance
    ) -> tuple[Array, Array]:
        """:meth:`values_and_gradients` at the pose ``q (n,)`` (the default: the pose unused)."""
        del q
        return self.values_and_gradients(J, dJ, ft)

    def confirm_at(self, q: Array, J: Array, ft: FaultTolerance) -> Array:
        """:meth:`confirm` at the pose ``q (n,)`` (the default: the pose unused)."""
        del q
        return self.confirm(J, ft)

    def with_value(self, value: float) -> Objective:
        """The objective with the value its name carries after a colon (``slowed:0.5``).

        Raises:
            InvalidInputError: for an objective whose name takes no value.
        """
        raise InvalidInputError(f"the {self.name} objective takes no value, got {value!r}")

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def _svd_locked_values(J: Array, ft: FaultTolerance) -> Array:
    tol = np.array([ZERO_RTOL * np.linalg.norm(J, 2)])
    values, _ = locked_svd(J[None], ft.subsets, tol)
    return np.asarray(values[0])


class WorstCase(Objective):
    r""":math:`{}^f\sigma_m`: the dexterity left after the failure, in the task's units."""

    name = "worst-case"

    def values(self, ft: FaultTolerance) -> Array:
        return ft.locked_sigma_min

    def values_and_gradients(self, J: Array, dJ: Array, ft: FaultTolerance) -> tuple[Array, Array]:
        return ft.locked_sigma_min, locked_sigma_gradients(J, dJ, ft)

    def confirm(self, J: Array, ft: FaultTolerance) -> Array:
        return _svd_locked_values(J, ft)


class Index(Objective):
    r""":math:`{}^f\sigma_m / \sigma_1`: the same, scale-free (the index, per subset)."""

    name = "index"

    def values(self, ft: FaultTolerance) -> Array:
        s1 = ft.sigma[..., :1]
        return np.where(s1 > 0, ft.locked_sigma_min / np.where(s1 > 0, s1, 1.0), 0.0)

    def values_and_gradients(self, J: Array, dJ: Array, ft: FaultTolerance) -> tuple[Array, Array]:
        vals = ft.locked_sigma_min
        grad = locked_sigma_gradients(J, dJ, ft)
        s1 = float(ft.sigma[0])
        if s1 > 0:
            g1 = sigma_max_gradient(J, dJ)  # quotient rule on f_sigma_m / sigma_1
            grad = (grad * s1 - vals[:, None] * g1[None, :]) / s1**2
            vals = vals / s1
        return vals, grad

    def confirm(self, J: Array, ft: FaultTolerance) -> Array:
        values = _svd_locked_values(J, ft)
        s1 = np.linalg.norm(J, 2)
        return values / s1 if s1 > 0 else np.zeros_like(values)


class RelativeManipulability(Objective):
    r""":math:`\sqrt{N_f}`: the ratio of manipulability volumes after and before the failure
    (Roberts and Maciejewski); single failures only."""

    name = "relative-manipulability"
    single_failure_only = True

    def values(self, ft: FaultTolerance) -> Array:
        return ft.relative_manipulability

    def values_and_gradients(self, J: Array, dJ: Array, ft: FaultTolerance) -> tuple[Array, Array]:
        vals, grad = relative_manipulability_gradients(J, dJ)
        if ft.sigma[-1] <= 0:
            return np.zeros_like(vals), np.zeros_like(grad)
        return vals, grad

    def confirm(self, J: Array, ft: FaultTolerance) -> Array:
        """``prod(sigma(fJ)) / prod(sigma(J))`` from singular values (they keep the digits a
        ratio of determinants loses near singular poses)."""
        n = J.shape[1]
        s = np.linalg.svd(J, compute_uv=False)
        if s[-1] <= ZERO_RTOL * s[0]:
            return np.zeros(n)
        ratio = np.array(
            [
                float(np.prod(np.linalg.svd(np.delete(J, f, 1), compute_uv=False) / s))
                for f in range(n)
            ]
        )
        return np.where(ratio > ZERO_RTOL, ratio, 0.0)


class VelocityCapacity(Objective):
    r"""The tool speed guaranteed in every direction after each joint locks [m/s].

    The inradius of the velocity zonotope :math:`\{{}^fJ\dot q : |\dot q_i| \le v_i\}` of the
    task's linear rows in physical units, with the arm's velocity limits
    (:mod:`ftarm.measures.capacity`); for a task without linear rows, of its angular rows
    [rad/s]. Single failures only. Build it with :meth:`for_arm`.

    Args:
        limits: The joint velocity limits [rad/s or m/s], shape ``(n,)``.
        rows: The task Jacobian's rows of the block (linear, else angular).
        factors: Per joint, what turns the block's unitless columns into physical ones
            (``L`` for a revolute joint's linear rows, ...).
        unit: ``"m/s"`` or ``"rad/s"``.
        whole_task: Whether the block is the whole task (a pose task's linear block is not:
            a structural zero of the pose leaves it its speed).
    """

    name = "velocity-capacity"
    single_failure_only = True

    #: The share of its velocity limit the failed joint keeps (0: it locks).
    alpha: float = 0.0

    def __init__(
        self,
        limits: Array | None = None,
        rows: tuple[int, ...] = (),
        factors: Array | None = None,
        unit: str = "m/s",
        whole_task: bool = True,
    ) -> None:
        if limits is None or factors is None or not rows:
            raise InvalidInputError(
                f"the {self.name} objective needs the arm's velocity limits: build it "
                f"with {type(self).__name__}.for_arm(arm), or pass the arm to get_objective"
            )
        self.limits = np.asarray(limits, dtype=float)
        self.rows = rows
        self.factors = np.asarray(factors, dtype=float)
        self.unit = unit
        self.whole_task = whole_task

    @classmethod
    def for_arm(cls, arm: Any, velocity_limits: Array | None = None) -> VelocityCapacity:
        """The objective for ``arm``, with its description's velocity limits or given ones."""
        from ftarm.arm.model import velocity_limits as arm_limits

        limits = arm_limits(arm.kin, velocity_limits)
        task = arm.task
        linear = tuple(k for k, r in enumerate(task.rows) if r < 3)
        col = np.where(arm.kin.prismatic, task.length, 1.0)
        if linear:
            return cls(limits, linear, task.length / col, "m/s", len(linear) == task.m)
        return cls(limits, tuple(range(task.m)), 1.0 / col, "rad/s")

    def physical(self, J: Array) -> Array:
        """The block's rows of task Jacobians ``(..., m, n)`` in physical units."""
        return np.take(J, self.rows, axis=-2) * self.factors

    def values(self, ft: FaultTolerance) -> Array:
        raise InvalidInputError("the velocity-capacity objective needs the Jacobians (values_of)")

    def values_of(self, J: Array, ft: FaultTolerance) -> Array:
        del ft
        return slowed_inradii(self.physical(J), self.limits, self.alpha)

    def values_and_gradients(self, J: Array, dJ: Array, ft: FaultTolerance) -> tuple[Array, Array]:
        """The values and their analytic gradients: the inradius is a minimum of smooth
        functions of J, each joint's the active facet's
        (:func:`ftarm.measures.capacity.slowed_inradii_gradients`)."""
        del ft
        return slowed_inradii_gradients(
            self.physical(J), self.physical(dJ), self.limits, self.alpha
        )

    def confirm(self, J: Array, ft: FaultTolerance) -> Array:
        """Each locked joint's inradius by the general facet enumeration (not the batch)."""
        block = self.physical(J)
        return np.array(
            [
                zonotope_inradius(
                    block, np.where(np.arange(J.shape[1]) == f, self.alpha, 1.0) * self.limits
                )
                for f in range(J.shape[1])
            ]
        )

    def __repr__(self) -> str:
        return f"VelocityCapacity(unit={self.unit!r})"


class SlowedJoint(VelocityCapacity):
    r"""The tool speed guaranteed in every direction after each joint slows to ``alpha`` of its
    velocity limit [m/s] (``slowed:ALPHA``; ``slowed`` alone is ``slowed:0.5``).

    :class:`VelocityCapacity` with the failed joint's generator scaled by ``alpha`` instead of
    removed (:func:`ftarm.measures.capacity.slowed_inradii`): ``slowed:0`` is the velocity
    capacity after a lock, ``slowed:1`` the healthy arm's for every joint. Build it with
    :meth:`for_arm` and :meth:`with_value`.
    """

    name = "slowed"

    #: The speed share of a plain ``slowed``.
    DEFAULT_ALPHA: ClassVar[float] = 0.5

    alpha = DEFAULT_ALPHA

    def with_value(self, value: float) -> SlowedJoint:
        """The same objective with the slowed joint at ``value`` of its limit, in ``[0, 1]``.

        Raises:
            InvalidInputError: for a share outside ``[0, 1]`` or not finite.
        """
        if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
            raise InvalidInputError(
                f"the slowed objective's speed share must be in [0, 1], e.g. slowed:0.5, got "
                f"{value!r}"
            )
        out = copy.copy(self)
        out.alpha = float(value)
        out.name = f"slowed:{value:g}"
        return out

    def __repr__(self) -> str:
        return f"SlowedJoint(alpha={self.alpha:g}, unit={self.unit!r})"


class FreeSwinging(Objective):
    r""":math:`\sigma_m(\tilde J_f)`: the dexterity left when joint ``f`` swings free (unitless).

    The m-th singular value of the acceleration-level Jacobian :math:`\tilde J_f = J_a - J_f
    M_{ff}^{-1} M_{fa}` (:mod:`ftarm.measures.free_swinging`), the task rows normalised by
    ``L`` as for :class:`WorstCase`; the same values as
    :func:`ftarm.failure.modes.audit_failure_mode` with ``"free"``. It needs the inertia
    matrix M(q) (Pinocchio's CRBA) at every pose, so it works through the ``*_at`` methods;
    its gradient is a central difference in each joint (J moved along ``dJ[j]``, M
    recomputed). Single failures only. Build it with :meth:`for_arm`.

    Args:
        arm: The arm (:class:`ftarm.arm.arm.Arm`) whose inertias to use.
    """

    name = "free-swinging"
    single_failure_only = True

    #: A free joint may span what the locked one cannot (it moves with the others), so a
    #: structural zero of the locked measure does not stop the search.
    whole_task = False

    #: The central difference step of the gradient [rad or m].
    STEP: ClassVar[float] = 1e-6

    def __init__(self, arm: Any = None) -> None:
        if arm is None:
            raise InvalidInputError(
                "the free-swinging objective needs the arm's inertias: build it with "
                "FreeSwinging.for_arm(arm), or pass the arm to get_objective"
            )
        from ftarm.arm.dynamics import check_inertias, column_scales, inertia_matrix

        check_inertias(arm, inertia_matrix(arm, arm.pose("middle")))
        self.arm = arm
        self.scales = column_scales(arm)

    @classmethod
    def for_arm(cls, arm: Any) -> FreeSwinging:
        """The objective for ``arm``.

        Raises:
            ModelError: when a joint moves no inertia in the arm's description.
        """
        return cls(arm)

    def inertias(self, Q: Array) -> Array:
        """M at poses ``Q (..., n)`` in the task Jacobian's joint coordinates, ``(..., n, n)``."""
        from ftarm.arm.dynamics import inertia_matrices

        Qa = np.asarray(Q, dtype=float)
        M = inertia_matrices(self.arm, Qa.reshape(-1, Qa.shape[-1]))
        return scaled_inertia(M, self.scales).reshape((*Qa.shape, Qa.shape[-1]))

    def values(self, ft: FaultTolerance) -> Array:
        raise InvalidInputError("the free-swinging objective needs the poses (values_at)")

    def values_and_gradients(self, J: Array, dJ: Array, ft: FaultTolerance) -> tuple[Array, Array]:
        raise InvalidInputError(
            "the free-swinging objective needs the pose (values_and_gradients_at)"
        )

    def confirm(self, J: Array, ft: FaultTolerance) -> Array:
        raise InvalidInputError("the free-swinging objective needs the pose (confirm_at)")

    def values_at(self, Q: Array, J: Array, ft: FaultTolerance) -> Array:
        del ft
        return free_swinging_sigma_min(J, self.inertias(Q))

    def values_and_gradients_at(
        self, q: Array, J: Array, dJ: Array, ft: FaultTolerance
    ) -> tuple[Array, Array]:
        """The values and their central differences in each joint: J moved along ``dJ[j]``
        (second order, as the pose moves) and M recomputed at ``q +- h e_j``, in one batch."""
        del ft
        n = J.shape[1]
        h = self.STEP
        E = h * np.eye(n)
        Q = np.concatenate((q[None], q + E, q - E))
        JJ = np.concatenate((J[None], J + h * dJ, J - h * dJ))
        vals = free_swinging_sigma_min(JJ, self.inertias(Q))
        grad = ((vals[1 : n + 1] - vals[n + 1 :]) / (2 * h)).T
        return vals[0], grad

    def confirm_at(self, q: Array, J: Array, ft: FaultTolerance) -> Array:
        """Each free joint's value from a fresh CRBA and one SVD of its
        :math:`\tilde J_f` (the audit's path)."""
        from ftarm.arm.dynamics import inertia_matrix
        from ftarm.measures.free_swinging import free_swinging_jacobian

        del ft
        M = scaled_inertia(inertia_matrix(self.arm, q), self.scales)
        m, n = J.shape
        s1 = float(np.linalg.norm(J, 2))
        out = np.zeros(n)
        for f in range(n):
            if n - 1 >= m:
                s = float(np.linalg.svd(free_swinging_jacobian(J, M, f), compute_uv=False)[m - 1])
                out[f] = s if s > ZERO_RTOL * s1 else 0.0
        return out

    def __repr__(self) -> str:
        return f"FreeSwinging(arm={self.arm.name!r})"


#: The objectives by name (the command line's ``--objective`` choices).
OBJECTIVE_TYPES: dict[str, type[Objective]] = {
    cls.name: cls
    for cls in (
        WorstCase,
        Index,
        RelativeManipulability,
        VelocityCapacity,
        FreeSwinging,
        SlowedJoint,
    )
}
assert tuple(OBJECTIVE_TYPES) == OBJECTIVES, "ftarm.defaults.OBJECTIVES lists the same names"


def _number(text: str, objective: object) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise InvalidInputError(f"the value after the colon must be a number, got {objective!r}")
    return value


def get_objective(objective: str | Objective, failures: int = 1, arm: Any = None) -> Objective:
    """An objective from its name (case and ``_``/``-`` do not matter) or as given.

    Args:
        objective: A name of :data:`OBJECTIVE_TYPES` (``slowed`` may carry its speed share:
            ``slowed:0.25``) or an :class:`Objective`.
        failures: Joints locked at once.
        arm: The arm, for objectives that need its data (the velocity limits).

    Raises:
        InvalidInputError: for an unknown name, a value the objective does not take or out of
            its range, or a single-failure objective with ``failures > 1``.
        ModelError: for the free-swinging objective of an arm without inertias.
    """
    if isinstance(objective, Objective):
        chosen = objective
    else:
        key, sep, text = str(objective).strip().lower().replace("_", "-").partition(":")
        if key not in OBJECTIVE_TYPES:
            raise InvalidInputError(
                f"unknown objective {objective!r}; choose one of {', '.join(OBJECTIVE_TYPES)}"
            )
        kind = OBJECTIVE_TYPES[key]
        chosen = kind() if arm is None else kind.for_arm(arm)
        if sep:
            chosen = chosen.with_value(_number(text, objective))
    if chosen.single_failure_only and failures != 1:
        raise InvalidInputError(f"the {chosen.name} objective is for single failures")
    return chosen
