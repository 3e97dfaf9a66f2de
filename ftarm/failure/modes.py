r"""Failure modes beyond a locked joint: a joint that swings free, a joint that slows down, and
the tool speed each leaves, in physical units.

Three modes of a failed joint ``f`` (see docs/theory.md, "Failure modes"):

- ``locked``: the joint holds still; its column leaves the Jacobian (ftarm's classic measure).
- ``free``: the drive loses torque and the joint swings. Moved slowly from rest, the free joint
  follows the others through the inertia coupling, :math:`\ddot q_f = -M_{ff}^{-1}(M_{fa}
  \ddot q_a + g_f)`, so the tip accelerates by :math:`\tilde J_f \ddot q_a + d_f` with the
  acceleration-level Jacobian :math:`\tilde J_f = J_a - J_f M_{ff}^{-1} M_{fa}` and the drift
  :math:`d_f = -J_f M_{ff}^{-1} g_f` when the others hold still (M from Pinocchio's CRBA over
  the arm's joints, g its generalized gravity; the joints outside the arm are held). Gravity
  then brings the joint to rest at a stable equilibrium or a limit, where brakes make it a
  locked joint: the locked measure at that resting angle is reported too.
- ``slow:ALPHA``: the joint still moves, at ``ALPHA`` times its velocity limit
  (``0 <= ALPHA <= 1``; 0 is a lock); its column is scaled by ``ALPHA``.

For each mode and joint: the smallest singular value left (task rows normalised by ``L`` as
everywhere in ftarm) and the **speed left**: the inradius of the velocity zonotope
:math:`\{J\dot q : |\dot q_i| \le v_i\}` of the task's linear rows [m/s] and of its angular
rows [rad/s] (:mod:`ftarm.measures.capacity`), with the URDF's velocity limits or given ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.arm.dynamics import check_inertias, column_scales, gravity_torques, inertia_matrix
from ftarm.arm.model import velocity_limits as model_velocity_limits
from ftarm.exceptions import InvalidInputError
from ftarm.measures.capacity import zonotope_inradius
from ftarm.measures.free_swinging import free_swinging_jacobian, scaled_inertia
from ftarm.measures.locked import ZERO_RTOL, fault_tolerance

__all__ = [
    "FAILURE_KINDS",
    "FailureMode",
    "FailureModeAudit",
    "JointFailure",
    "audit_failure_mode",
    "free_swinging_jacobian",
    "gravity_torques",
    "inertia_matrix",
    "resting_angles",
    "velocity_limits",
]

#: The kinds of failure a joint can have.
FAILURE_KINDS = ("locked", "free", "slow")

#: A joint whose generalized gravity varies by less than this share of the arm's weight scale
#: (total mass x |g| x 1 m) is neutral under gravity: it stays where it is.
_NEUTRAL_RTOL = 1e-12


@dataclass(frozen=True)
class FailureMode:
    """How a joint fails: ``locked``, ``free`` (swings under gravity) or ``slow`` at ``alpha``.

    Attributes:
        kind: One of :data:`FAILURE_KINDS`.
        alpha: For ``slow``: the share of its velocity limit the joint keeps, in ``[0, 1]``.
    """

    kind: str = "locked"
    alpha: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in FAILURE_KINDS:
            raise InvalidInputError(
                f"unknown failure mode {self.kind!r}: use locked, free or slow:ALPHA"
            )
        a = self.alpha
        if not isinstance(a, (int, float)) or isinstance(a, bool) or not 0.0 <= a <= 1.0:
            raise InvalidInputError(
                f"the slowed joint's share of its speed must be between 0 and 1, got {a!r}"
            )
        if self.kind != "slow" and a != 0.0:
            raise InvalidInputError(f"only a slow failure takes a speed share, not {self.kind}")

    @classmethod
    def parse(cls, text: str) -> FailureMode:
        """Read ``locked``, ``free`` or ``slow:ALPHA`` (e.g. ``slow:0.5``)."""
        kind, sep, rest = str(text).strip().partition(":")
        if kind != "slow":
            if sep:
                raise InvalidInputError(f"{kind!r} takes no value, got {text!r}")
            return cls(kind)
        try:
            alpha = float(rest)
        except ValueError:
            raise InvalidInputError(
                f"slow needs the share of speed left, e.g. slow:0.5, got {text!r}"
            ) from None
        if not math.isfinite(alpha):
            raise InvalidInputError(f"the speed share must be a finite number, got {rest!r}")
        return cls("slow", alpha)

    @property
    def label(self) -> str:
        """``locked``, ``free`` or ``slow:ALPHA``."""
        return f"slow:{self.alpha:g}" if self.kind == "slow" else self.kind


def velocity_limits(arm: Arm, given: ArrayLike | None = None) -> NDArray[np.float64]:
    """The arm's joint velocity limits [rad/s or m/s]: given ones, or the description's
    (:func:`ftarm.arm.model.velocity_limits`)."""
    return model_velocity_limits(arm.kin, given)


_velocity_limits = velocity_limits  # the name the audit's keyword argument shadows


def _weight_scale(arm: Arm) -> float:
    model = arm.kin.model
    mass = sum(float(model.inertias[i].mass) for i in range(model.njoints))
    return mass * float(np.linalg.norm(model.gravity.linear))


def resting_angles(arm: Arm, q: ArrayLike, joint: int) -> tuple[float, tuple[float, ...]]:
    r"""Where a free joint comes to rest under gravity with the other joints held.

    With the others held, everything beyond a revolute joint turns rigidly about its axis, so
    its generalized gravity is a sinusoid :math:`g_f(\theta) = g_0\cos t + g_1 \sin t` in
    :math:`t = \theta - q_f`, fixed by two RNEA evaluations; its stable equilibria (potential
    minima) are exact. Moved slowly from ``q``, the joint goes downhill to the first stable
    equilibrium, or to the limit in the way. A prismatic joint's gravity is constant: it slides
    to a limit, or stays (neutral).

    Args:
        arm: The arm.
        q: The configuration at the failure [rad or m].
        joint: The free joint's index.

    Returns:
        ``(rest, stable)``: the value it comes to rest at [rad or m], and every stable
        equilibrium inside its limits (empty when it is neutral or has none there).
    """
    qv = np.array(arm.check_q(q, within_limits=False), dtype=float)
    lo, hi = float(arm.lower[joint]), float(arm.upper[joint])
    start = float(qv[joint])
    g0 = float(gravity_torques(arm, qv)[joint])
    tol = _NEUTRAL_RTOL * max(_weight_scale(arm), math.ulp(1.0))
    if arm.kin.prismatic[joint]:
        if abs(g0) <= tol:
            return start, ()
        return (lo if g0 > 0 else hi), ()
    shifted = qv.copy()
    shifted[joint] = start + math.pi / 2
    g1 = float(gravity_torques(arm, shifted)[joint])
    if math.hypot(g0, g1) <= tol:
        return start, ()
    stable_t = math.atan2(g1, g0) - math.pi / 2  # g(t) = R cos(t - phi); g' > 0 here
    continuous = bool(arm.kin.continuous[joint])
    stable = _in_range(start + stable_t, lo, hi, continuous)
    if abs(g0) <= tol:
        return start, stable
    # Downhill: the first zero of g met in the direction of -g0 is a stable one.
    t = (stable_t % (2 * math.pi)) if g0 < 0 else (stable_t % (2 * math.pi)) - 2 * math.pi
    rest = start + t
    if not continuous:
        rest = min(max(rest, lo), hi)
    elif rest > math.pi or rest < -math.pi:
        rest = math.remainder(rest, 2 * math.pi)
    return rest, stable


def _in_range(angle: float, lo: float, hi: float, continuous: bool) -> tuple[float, ...]:
    if continuous:
        return (math.remainder(angle, 2 * math.pi),)
    k0 = math.ceil((lo - angle) / (2 * math.pi))
    out = []
    k = k0
    while angle + 2 * math.pi * k <= hi:
        out.append(angle + 2 * math.pi * k)
        k += 1
    return tuple(out)


@dataclass(frozen=True)
class Capacity:
    """The speed guaranteed in every direction: inradii of the velocity zonotope.

    Attributes:
        linear: Of the task's linear rows [m/s], or ``None`` when the task has none.
        angular: Of the task's angular rows [rad/s], or ``None`` when the task has none.
    """

    linear: float | None
    angular: float | None

    def to_dict(self) -> dict[str, float | None]:
        """``{"linear": m/s, "angular": rad/s}`` (``None`` for rows the task lacks)."""
        return {"linear": self.linear, "angular": self.angular}


@dataclass(frozen=True)
class JointFailure:
    """What is left when one joint fails in one mode.

    Attributes:
        name: The joint.
        sigma_min: The m-th singular value left (unitless, task rows normalised by ``L``).
        capacity: The speed left in every direction (:class:`Capacity`).
        drift_linear: Free only: the tip's acceleration at rest with the others held
            [m/s²], shape ``(3,)``; ``None`` otherwise.
        drift_angular: Free only: the same, angular [rad/s²].
        acceleration: Free only: the free joint's own initial acceleration [rad/s² or m/s²].
        rest: Free only: where it comes to rest [rad or m].
        rest_angles: Free only: its stable equilibria inside its limits [rad or m].
        sigma_min_at_rest: Free only: the locked measure with the joint locked at ``rest``.
    """

    name: str
    sigma_min: float
    capacity: Capacity
    drift_linear: NDArray[np.float64] | None = field(default=None, repr=False)
    drift_angular: NDArray[np.float64] | None = field(default=None, repr=False)
    acceleration: float | None = None
    rest: float | None = None
    rest_angles: tuple[float, ...] = ()
    sigma_min_at_rest: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``name``, ``sigma_min``, ``velocity_capacity`` and, for a free joint,
        ``drift`` ({``linear`` m/s², ``angular`` rad/s²}), ``acceleration``, ``rest``,
        ``rest_angles`` and ``sigma_min_at_rest``."""
        out: dict[str, Any] = {
            "name": self.name,
            "sigma_min": self.sigma_min,
            "velocity_capacity": self.capacity.to_dict(),
        }
        if self.drift_linear is not None and self.drift_angular is not None:
            out["drift"] = {
                "linear": self.drift_linear.tolist(),
                "angular": self.drift_angular.tolist(),
            }
            out.update(
                acceleration=self.acceleration,
                rest=self.rest,
                rest_angles=list(self.rest_angles),
                sigma_min_at_rest=self.sigma_min_at_rest,
            )
        return out


@dataclass(frozen=True)
class FailureModeAudit:
    """An arm's audit at one pose for one failure mode, per joint and in the worst case.

    Attributes:
        info: Identity keys (robot, tip, task, length, joint_names).
        q: The configuration [rad or m].
        failure: The mode.
        joints: One :class:`JointFailure` per arm joint, in order.
        healthy: The speed the healthy arm guarantees in every direction.
        limits: The joint velocity limits used [rad/s or m/s].
    """

    info: dict[str, Any]
    q: NDArray[np.float64]
    failure: FailureMode
    joints: tuple[JointFailure, ...]
    healthy: Capacity
    limits: NDArray[np.float64]

    @property
    def worst_case(self) -> float:
        """The smallest ``sigma_min`` over the joints."""
        return min(j.sigma_min for j in self.joints)

    @property
    def worst_joint(self) -> str:
        """The joint whose failure leaves the least (the first on ties)."""
        return min(self.joints, key=lambda j: j.sigma_min).name

    def worst_capacity(self) -> Capacity:
        """The least speed left over the joints, linear and angular separately."""

        def least(values: list[float | None]) -> float | None:
            known = [v for v in values if v is not None]
            return min(known) if known else None

        return Capacity(
            least([j.capacity.linear for j in self.joints]),
            least([j.capacity.angular for j in self.joints]),
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON form (docs/cli.md, ``audit --failure``): the identity keys, ``q``,
        ``failure``, ``joints``, ``worst_case``, ``worst_joint``, ``velocity_limits`` and
        ``velocity_capacity`` ({``healthy``, ``per_joint``, ``worst``})."""
        return {
            **self.info,
            "q": self.q.tolist(),
            "failure": self.failure.label,
            "joints": [j.to_dict() for j in self.joints],
            "worst_case": self.worst_case,
            "worst_joint": self.worst_joint,
            "velocity_limits": self.limits.tolist(),
            "velocity_capacity": {
                "healthy": self.healthy.to_dict(),
                "per_joint": {j.name: j.capacity.to_dict() for j in self.joints},
                "worst": self.worst_capacity().to_dict(),
            },
        }


def _m_th(J: NDArray[np.float64], m: int, sigma_1: float) -> float:
    if J.shape[1] < m:
        return 0.0
    s = float(np.linalg.svd(J, compute_uv=False)[m - 1])
    return 0.0 if s <= ZERO_RTOL * sigma_1 else s


def _capacity(arm: Arm, J6: NDArray[np.float64], v: NDArray[np.float64]) -> Capacity:
    rows = arm.task.rows
    linear = [r for r in rows if r < 3]
    angular = [r for r in rows if r >= 3]
    return Capacity(
        zonotope_inradius(J6[linear], v) if linear else None,
        zonotope_inradius(J6[angular], v) if angular else None,
    )


def _free(arm: Arm, q: NDArray[np.float64], f: int, context: dict[str, Any]) -> JointFailure:
    J, J6, M, g, v = (context[k] for k in ("J", "J6", "M", "g", "v"))
    name = arm.joint_names[f]
    others = [i for i in range(arm.n) if i != f]
    accel = -g[f] / M[f, f]
    drift = J6[:, f] * accel
    rest, stable = resting_angles(arm, q, f)
    at_rest = q.copy()
    at_rest[f] = rest
    measures = fault_tolerance(arm.jacobian(at_rest))
    return JointFailure(
        name=name,
        sigma_min=_m_th(free_swinging_jacobian(J, context["Ms"], f), arm.m, context["sigma_1"]),
        capacity=_capacity(arm, free_swinging_jacobian(J6, M, f), v[others]),
        drift_linear=drift[:3],
        drift_angular=drift[3:],
        acceleration=float(accel),
        rest=float(rest),
        rest_angles=stable,
        sigma_min_at_rest=float(measures.locked_sigma_min[f]),
    )


def audit_failure_mode(
    arm: Arm,
    q: ArrayLike,
    failure: FailureMode | str = "locked",
    *,
    velocity_limits: ArrayLike | None = None,
    within_limits: bool = True,
) -> FailureModeAudit:
    """Audit an arm at one pose for one failure mode: per joint, and the worst case.

    Args:
        arm: The arm and its task space.
        q: Configuration, one value per arm joint [rad or m].
        failure: A :class:`FailureMode` or its text (``locked``, ``free``, ``slow:0.5``).
        velocity_limits: Joint velocity limits [rad/s or m/s], or ``None`` for the
            description's.
        within_limits: Refuse a configuration outside the joint limits.

    Returns:
        The :class:`FailureModeAudit`.

    Raises:
        InvalidInputError: for a bad mode, configuration or velocity limits.
        ModelError: for a description without velocity limits (and none given), or, for a
            free failure, without inertias.

    Example:
        >>> import ftarm
        >>> from ftarm.failure.modes import audit_failure_mode
        >>> arm = ftarm.load_arm("panda")
        >>> q = arm.sample(1, seed=2)[0]
        >>> slowed = audit_failure_mode(arm, q, "slow:0.5")
        >>> locked = audit_failure_mode(arm, q, "locked")
        >>> bool(slowed.worst_case > locked.worst_case)
        True
        >>> classic = ftarm.audit_pose(arm, q).measures.worst_case
        >>> round(locked.worst_case, 9) == round(float(classic), 9)
        True
    """
    mode = failure if isinstance(failure, FailureMode) else FailureMode.parse(failure)
    qv = arm.check_q(q, within_limits=within_limits)
    v = _velocity_limits(arm, velocity_limits)
    J6 = arm.spatial_jacobian(qv)
    J = arm.jacobian(qv)
    sigma_1 = float(np.linalg.svd(J, compute_uv=False)[0]) if J.size else 0.0
    joints: list[JointFailure] = []
    if mode.kind == "free":
        M, g = inertia_matrix(arm, qv), gravity_torques(arm, qv)
        check_inertias(arm, M)
        # J's columns are the physical ones times column_scale: M in the same coordinates
        Ms = scaled_inertia(M, column_scales(arm))
        context = {"J": J, "J6": J6, "M": M, "Ms": Ms, "g": g, "v": v, "sigma_1": sigma_1}
        joints = [_free(arm, qv, f, context) for f in range(arm.n)]
    else:
        locked = fault_tolerance(J).locked_sigma_min if mode.kind == "locked" else None
        for f, name in enumerate(arm.joint_names):
            scale = np.ones(arm.n)
            scale[f] = 0.0 if mode.kind == "locked" else mode.alpha
            sigma = float(locked[f]) if locked is not None else _m_th(J * scale, arm.m, sigma_1)
            joints.append(JointFailure(name, sigma, _capacity(arm, J6, v * scale)))
    return FailureModeAudit(
        info=arm.info(),
        q=qv,
        failure=mode,
        joints=tuple(joints),
        healthy=_capacity(arm, J6, v),
        limits=v,
    )
