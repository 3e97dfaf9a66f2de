r"""Motions that stay recoverable: follow a tip path while keeping the worst case high.

A redundant arm can follow a tip path with many joint motions; they differ in their
self-motion. Two are computed from the same start, waypoint by waypoint, each one's joints
put on the next waypoint by position-level inverse kinematics (:func:`ftarm.arm.ik.solve_ik`,
damped least squares, so every correction is a minimum-norm step):

- **minimum norm**: from the previous pose straight to the next waypoint (the pseudo-inverse
  motion :math:`\dot q = J^+ \dot x`);
- **planned**: first a self-motion along the gradient of the worst case projected into the
  null space of J (gradient projection), :math:`\Delta q_N = s\,\delta\,
  \frac{(I - J^+ J)\,\nabla w}{\lVert (I - J^+ J)\,\nabla w \rVert}`, then the same correction.
  :math:`w` is a soft minimum of :math:`{}^f\sigma_m` over the joints (its gradient weighs the
  near-critical joints, so the step does not chatter when the critical joint changes), and the
  step length :math:`s \in \{0, \tfrac14, \tfrac12, 1\}` (of at most :math:`\delta` rad) is the
  one whose corrected pose has the largest worst case, a line search that never does worse
  than the minimum-norm step from the same pose.

**Failure injection.** For every joint f and every failure time t on a grid, joint f locks at
its value at t; the other joints go on along the rest of the path (inverse kinematics per
waypoint with f fixed, from the previous pose). The largest tip error on the rest of the path
says whether the arm recovers: a (f, t) is recoverable when it stays within the recovery
tolerance (Jamisola, Maciejewski and Roberts, 2006).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.arm.ik import Goals, IKSettings, goal_columns, solve_ik, tip_errors
from ftarm.cell.constraints import ActiveConstraints, Constraints, resolve, smallest_margin
from ftarm.checks import is_count
from ftarm.exceptions import InvalidInputError, PathNotFollowedError
from ftarm.measures.locked import fault_tolerance
from ftarm.search.objectives import WorstCase

if TYPE_CHECKING:
    from ftarm.failure.recoverability import RecoverabilityPlan

#: Default number of waypoints of a circle or line, and its duration [s].
DEFAULT_WAYPOINTS = 100
DEFAULT_DURATION = 10.0

#: Default size of a circle (radius) or line (length) [m].
DEFAULT_SIZE = 0.1

#: Planes a circle may lie in, by their two world axes.
PLANES = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}

#: Step lengths tried by the planned motion, as shares of its largest self-motion step.
STEP_SHARES = (0.0, 0.25, 0.5, 1.0)


@dataclass(frozen=True)
class TipPath:
    """Tip goals at times: what both motions follow.

    Attributes:
        time: Time of each waypoint ``(N,)`` [s], increasing.
        goals: The waypoints, in the task's goal columns.
        kind: ``"file"``, ``"circle"`` or ``"line"``.
        size: The circle's radius or the line's length [m] (``None`` for a file).
        centre: The circle's centre or the line's midpoint [m] (``None`` for a file).
    """

    time: NDArray[np.float64] = field(repr=False)
    goals: Goals = field(repr=False)
    kind: str
    size: float | None = None
    centre: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if len(self.time) != len(self.goals) or len(self.time) < 2:
            raise InvalidInputError(
                f"a path needs at least 2 waypoints with one time each, got {len(self.goals)} "
                f"waypoints and {len(self.time)} times"
            )
        if not np.all(np.diff(self.time) > 0):
            k = int(np.flatnonzero(np.diff(self.time) <= 0)[0]) + 1
            raise InvalidInputError(
                f"the path's times must increase; waypoint {k + 1} is at {self.time[k]:g} s, after "
                f"{self.time[k - 1]:g} s"
            )

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``kind``, ``waypoints``, ``duration``, ``size``, ``centre``, ``time``,
        ``targets`` (one list per waypoint, in the task's goal columns)."""
        return {
            "kind": self.kind,
            "waypoints": len(self.time),
            "duration": float(self.time[-1] - self.time[0]),
            "size": self.size,
            "centre": None if self.centre is None else list(self.centre),
            "time": self.time.tolist(),
            "targets": self.goals.values.tolist(),
        }


def _times(waypoints: int, duration: float) -> NDArray[np.float64]:
    if not is_count(waypoints, 2):
        raise InvalidInputError(f"a path needs at least 2 waypoints, got {waypoints!r}")
    if not (math.isfinite(duration) and duration > 0):
        raise InvalidInputError(f"the duration must be a positive number of seconds: {duration}")
    return np.linspace(0.0, duration, waypoints)


def _with_orientation(arm: Arm, points: NDArray[np.float64], rpy: ArrayLike | None) -> Goals:
    """Goals from world points ``(N, 3)``: the task's linear rows, and ``rpy`` held."""
    linear = [i for i in arm.task.rows if i < 3]
    columns = goal_columns(arm.task)
    values = points[:, linear]
    if len(columns) > len(linear):
        if rpy is None:
            raise InvalidInputError(
                f"task {arm.task.name} needs an orientation along the path (roll, pitch, yaw)"
            )
        values = np.hstack([values, np.tile(np.asarray(rpy, dtype=float), (len(points), 1))])
    return Goals.of(arm.task, values)


def circle_path(
    arm: Arm,
    centre: ArrayLike,
    radius: float,
    *,
    plane: str = "xy",
    orientation: ArrayLike | None = None,
    waypoints: int = DEFAULT_WAYPOINTS,
    duration: float = DEFAULT_DURATION,
) -> TipPath:
    """One turn of a circle: it starts at ``centre + radius * e1`` and turns from the plane's
    first axis towards its second.

    Args:
        arm: The arm; its task says which goal columns the waypoints have.
        centre: The centre ``(3,)`` [m], world frame.
        radius: The radius [m].
        plane: ``"xy"``, ``"xz"`` or ``"yz"``.
        orientation: roll, pitch, yaw [rad] held along the path (tasks with angular rows).
        waypoints: Waypoints, the last one back at the start.
        duration: Time of the turn [s].
    """
    if not (math.isfinite(radius) and radius > 0):
        raise InvalidInputError(
            f"the circle's radius must be a positive number of metres: {radius}"
        )
    if plane not in PLANES:
        raise InvalidInputError(f"unknown plane {plane!r}; valid: {', '.join(PLANES)}")
    c = _point(centre, "centre")
    t = _times(waypoints, duration)
    a, b = PLANES[plane]
    angle = 2 * math.pi * (t - t[0]) / (t[-1] - t[0])
    points = np.tile(c, (len(t), 1))
    points[:, a] += radius * np.cos(angle)
    points[:, b] += radius * np.sin(angle)
    return TipPath(t, _with_orientation(arm, points, orientation), "circle", radius, tuple(c))


def line_path(
    arm: Arm,
    centre: ArrayLike,
    length: float,
    *,
    direction: ArrayLike = (1.0, 0.0, 0.0),
    orientation: ArrayLike | None = None,
    waypoints: int = DEFAULT_WAYPOINTS,
    duration: float = DEFAULT_DURATION,
) -> TipPath:
    """A straight line of ``length`` through its midpoint ``centre``, along ``direction``.

    Args:
        arm: The arm.
        centre: The midpoint ``(3,)`` [m], world frame.
        length: The length [m].
        direction: The direction of travel ``(3,)`` (normalised here).
        orientation: roll, pitch, yaw [rad] held along the path (tasks with angular rows).
        waypoints: Waypoints, from one end to the other.
        duration: Time of the run [s].
    """
    if not (math.isfinite(length) and length > 0):
        raise InvalidInputError(f"the line's length must be a positive number of metres: {length}")
    c = _point(centre, "centre")
    unit = line_direction(direction)
    t = _times(waypoints, duration)
    s = (t - t[0]) / (t[-1] - t[0]) - 0.5
    points = c + np.outer(s * length, unit)
    return TipPath(t, _with_orientation(arm, points, orientation), "line", length, tuple(c))


def line_direction(direction: ArrayLike) -> NDArray[np.float64]:
    """The unit vector of a line's direction of travel ``(3,)``.

    Raises:
        InvalidInputError: The direction is not three finite numbers, or is zero.
    """
    d = _point(direction, "direction")
    norm = float(np.linalg.norm(d))
    if norm < 1e-12:
        raise InvalidInputError("the line's direction must not be zero")
    return d / norm


def _point(value: ArrayLike, what: str) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float).ravel()
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"the {what} must be three finite numbers x,y,z [m], got {value!r}")
    return arr


@dataclass(frozen=True)
class PlanSettings:
    """How the planned motion moves and how failures are injected.

    Attributes:
        step: Largest self-motion step of the planned motion per waypoint [rad or m].
        softness: Temperature of the soft minimum, as a share of the worst case.
        failure_times: Failure times on the grid (evenly over the path, its end excluded).
        recovery_tolerance: Largest tip position error of a recoverable failure [m].
        recovery_orientation_tolerance: The same for the orientation [rad] (pose tasks).
        ik: Iterations and tolerances of the inverse kinematics at each waypoint.
        lanes: Most lanes of the recoverability motion besides the two motions
            (:mod:`ftarm.failure.recoverability`).
        lane_spacing: Distance between neighbouring lanes along the start's self-motion
            [rad or m].
    """

    step: float = 0.05
    softness: float = 0.05
    failure_times: int = 20
    recovery_tolerance: float = 1e-3
    recovery_orientation_tolerance: float = 1e-2
    ik: IKSettings = field(default_factory=lambda: IKSettings(iterations=60))
    lanes: int = 96
    lane_spacing: float = 0.1

    def __post_init__(self) -> None:
        if not is_count(self.lanes, 0):
            raise InvalidInputError(f"the number of lanes must be a count, got {self.lanes!r}")
        for name in (
            "step",
            "softness",
            "recovery_tolerance",
            "recovery_orientation_tolerance",
            "lane_spacing",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidInputError(f"{name} must be a positive number, got {value}")
        if self.failure_times < 1:
            raise InvalidInputError(
                f"the number of failure times must be at least 1, got {self.failure_times}"
            )
        if self.ik.wrap:
            raise InvalidInputError("a motion cannot wrap joints through their limits")


@dataclass(frozen=True)
class Recovery:
    """The failure injection of one motion.

    Attributes:
        index: The waypoint at each failure time ``(T,)``.
        times: The failure times ``(T,)`` [s].
        locked_at: Each joint's value at each failure time ``(n, T)`` [rad or m].
        error: Largest tip position error on the rest of the path ``(n, T)`` [m].
        orientation_error: Largest tip orientation error there ``(n, T)`` [rad].
        recoverable: Within the recovery tolerances (and clear, with a cell) ``(n, T)``.
        clear: With collisions: whether the recovery stays clear (checked only where it is
            within the tolerances) ``(n, T)``; else ``None``.
    """

    index: NDArray[np.int64] = field(repr=False)
    times: NDArray[np.float64] = field(repr=False)
    locked_at: NDArray[np.float64] = field(repr=False)
    error: NDArray[np.float64] = field(repr=False)
    orientation_error: NDArray[np.float64] = field(repr=False)
    recoverable: NDArray[np.bool_] = field(repr=False)
    clear: NDArray[np.bool_] | None = field(default=None, repr=False)

    def reasons(self, tolerance: float, orientation_tolerance: float) -> list[list[str]]:
        """Why each failure is not recoverable ``(n, T)``: ``""`` (it is), ``"tip error"``,
        ``"orientation error"`` or ``"not clear"`` (within the tolerances, but the recovery
        collides or leaves the clearance)."""
        out = []
        for f in range(self.error.shape[0]):
            row = []
            for k in range(self.error.shape[1]):
                if self.recoverable[f, k]:
                    row.append("")
                elif self.error[f, k] > tolerance:
                    row.append("tip error")
                elif self.orientation_error[f, k] > orientation_tolerance:
                    row.append("orientation error")
                else:
                    row.append("not clear")
            out.append(row)
        return out


@dataclass(frozen=True)
class Motion:
    """One joint motion along the path, its fault tolerance and its failure injection.

    Attributes:
        name: ``"planned"``, ``"minimum_norm"`` or ``"recoverability"``.
        q: Configurations at the waypoints ``(N, n)`` [rad or m].
        position_error: Tip position error at each waypoint ``(N,)`` [m].
        orientation_error: Tip orientation error at each waypoint ``(N,)`` [rad].
        worst_case: Worst case (min over joints of the locked dexterity) ``(N,)``, unitless.
        critical: Critical joint at each waypoint ``(N,)``.
        limit_margin: Smallest distance of a joint from its limits ``(N,)`` [rad or m].
        clear: With collisions: whether each waypoint's pose is clear ``(N,)``; else ``None``.
        recovery: The failure injection.
    """

    name: str
    q: NDArray[np.float64] = field(repr=False)
    position_error: NDArray[np.float64] = field(repr=False)
    orientation_error: NDArray[np.float64] = field(repr=False)
    worst_case: NDArray[np.float64] = field(repr=False)
    critical: NDArray[np.int64] = field(repr=False)
    limit_margin: NDArray[np.float64] = field(repr=False)
    clear: NDArray[np.bool_] | None = field(repr=False)
    recovery: Recovery = field(repr=False)

    @property
    def worst_case_min(self) -> float:
        """Smallest worst case along the path (unitless)."""
        return float(self.worst_case.min())

    @property
    def worst_case_mean(self) -> float:
        """Mean worst case over the waypoints (unitless)."""
        return float(self.worst_case.mean())

    @property
    def tracking_error(self) -> float:
        """Largest tip position error along the path [m]."""
        return float(self.position_error.max())

    @property
    def recoverable_share(self) -> float:
        """Share of the (joint, failure time) pairs that are recoverable."""
        return float(np.mean(self.recovery.recoverable))

    def to_dict(self, joint_names: list[str]) -> dict[str, Any]:
        """JSON form (docs/cli.md, ``plan --json``)."""
        rec = self.recovery
        return {
            "worst_case_min": self.worst_case_min,
            "worst_case_mean": self.worst_case_mean,
            "tracking_error": self.tracking_error,
            "orientation_error": float(self.orientation_error.max()),
            "limit_margin": float(self.limit_margin.min()),
            "clear": None if self.clear is None else bool(self.clear.all()),
            "recoverable_share": self.recoverable_share,
            "worst_case": self.worst_case.tolist(),
            "critical_joint": [joint_names[int(c)] for c in self.critical],
            "q": self.q.tolist(),
            "recovery": {
                "times": rec.times.tolist(),
                "waypoints": rec.index.tolist(),
                "locked_at": rec.locked_at.tolist(),
                "error": rec.error.tolist(),
                "orientation_error": rec.orientation_error.tolist(),
                "recoverable": rec.recoverable.tolist(),
                "clear": None if rec.clear is None else rec.clear.tolist(),
            },
        }


@dataclass(frozen=True)
class PlanResult:
    """The planned and the minimum-norm motion along a path, from the same start (and the
    motion planned for recoverability, when asked for).

    Attributes:
        info: Identity keys of the arm.
        path: The path.
        start: ``"best"`` or ``"given"``: how the start pose was chosen.
        settings: The plan's settings.
        planned: The planned motion.
        minimum_norm: The minimum-norm motion.
        constraints: What the motions keep: ``collisions``, ``clearance``, ``limit_margins``.
        recoverability: The motion planned for recoverability
            (:mod:`ftarm.failure.recoverability`), or ``None``.
        search: What its search saw, or ``None``.
    """

    info: dict[str, Any]
    path: TipPath
    start: str
    settings: PlanSettings
    planned: Motion
    minimum_norm: Motion
    constraints: dict[str, Any] = field(repr=False)
    recoverability: Motion | None = field(default=None, repr=False)
    search: RecoverabilityPlan | None = field(default=None, repr=False)

    @property
    def motions(self) -> dict[str, Motion]:
        """The motions by their JSON key: planned, minimum_norm (and recoverability)."""
        out = {"planned": self.planned, "minimum_norm": self.minimum_norm}
        if self.recoverability is not None:
            out["recoverability"] = self.recoverability
        return out

    @property
    def time(self) -> NDArray[np.float64]:
        """The waypoints' times [s]."""
        return self.path.time

    @property
    def recovery_tolerance(self) -> float:
        """Largest tip error of a recoverable failure [m]."""
        return self.settings.recovery_tolerance

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (docs/cli.md, ``plan --json``)."""
        names = list(self.info["joint_names"])
        angular = len(goal_columns(self.path.goals.task)) > sum(
            1 for i in self.path.goals.task.rows if i < 3
        )
        s = self.settings
        return {
            **self.info,
            "columns": list(goal_columns(self.path.goals.task)),
            "path": self.path.to_dict(),
            "start": self.start,
            "start_q": self.planned.q[0].tolist(),
            "step": s.step,
            "failure_times": s.failure_times,
            "recovery_tolerance": {
                "position": s.recovery_tolerance,
                "orientation": s.recovery_orientation_tolerance if angular else None,
            },
            "constraints": self.constraints,
            "planned": self.planned.to_dict(names),
            "minimum_norm": self.minimum_norm.to_dict(names),
            "recoverability": None
            if self.recoverability is None or self.search is None
            else {
                **self.recoverability.to_dict(names),
                "search": self.search.to_dict(),
                "lanes": s.lanes,
                "lane_spacing": s.lane_spacing,
            },
        }


# --------------------------------------------------------------------------------------------
# The motions
# --------------------------------------------------------------------------------------------


def _soft_gradient(arm: Arm, q: NDArray[np.float64], softness: float) -> NDArray[np.float64]:
    """Gradient of a soft minimum of the locked dexterities at ``q`` [per rad or m]."""
    J, dJ = arm.jacobian_derivatives(q)
    values, grads = WorstCase().values_and_gradients(J, dJ, fault_tolerance(J))
    low = float(values.min())
    tau = softness * max(low, 1e-6) + 1e-9
    weights = np.exp(-(values - low) / tau)
    return np.asarray((weights @ grads) / weights.sum())


def _null_direction(arm: Arm, q: NDArray[np.float64], softness: float) -> NDArray[np.float64]:
    """The unit self-motion direction that raises the soft worst case most (or zeros)."""
    g = _soft_gradient(arm, q, softness)
    J = arm.jacobian(q)
    Ng = g - np.linalg.pinv(J) @ (J @ g)  # (I - J⁺J) g
    norm = float(np.linalg.norm(Ng))
    return Ng / norm if norm > 1e-12 else np.zeros_like(g)


def _worst_cases(arm: Arm, Q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[Any]]:
    ft = fault_tolerance(arm.jacobians(Q, method="direct"), method="direct")
    return np.asarray(ft.worst_case, dtype=float), np.argmin(ft.locked_sigma_min, axis=-1)


def _follow(
    arm: Arm,
    path: TipPath,
    q0: NDArray[np.float64],
    settings: PlanSettings,
    active: ActiveConstraints,
    planned: bool,
) -> NDArray[np.float64]:
    """The configurations of one motion along the path (the start at waypoint 0)."""
    N = len(path.time)
    Q = np.empty((N, arm.n))
    Q[0] = q0
    bounds = (active.lower, active.upper)
    shares = STEP_SHARES if planned else (0.0,)
    for k in range(1, N):
        q = Q[k - 1]
        direction = _null_direction(arm, q, settings.softness) if planned else np.zeros(arm.n)
        starts = np.array([q + s * settings.step * direction for s in shares])
        starts = np.clip(starts, active.lower, active.upper)
        goals = path.goals.take(np.full(len(starts), k))
        sol = solve_ik(arm, goals, starts, settings=settings.ik, bounds=bounds)
        ok = sol.solved
        if planned and active.clearance is not None and ok.sum() > 1:
            clear = ok & np.array(
                [bool(s) and active.passes(x) for s, x in zip(ok, sol.q, strict=True)]
            )
            ok = clear if clear.any() else ok  # prefer clear steps; report the rest
        if not ok.any():  # best effort: the smallest error; the caller judges the tracking
            ok = sol.position_error == sol.position_error.min()
        if planned:
            w, _ = _worst_cases(arm, sol.q)
            pick = int(np.argmax(np.where(ok, w, -np.inf)))
        else:
            pick = 0
        Q[k] = sol.q[pick]
    return Q


def recover(
    arm: Arm,
    path: TipPath,
    Q: NDArray[np.float64],
    joints: ArrayLike,
    at: ArrayLike,
    *,
    settings: PlanSettings | None = None,
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    give_up: bool = False,
) -> NDArray[np.float64]:
    """The motions after failures: joint ``joints[p]`` locks at waypoint ``at[p]``; the other
    joints follow the rest of the path, by inverse kinematics per waypoint from the previous
    pose.

    Args:
        arm: The arm.
        path: The path.
        Q: The motion before the failure ``(N, n)``, or one per problem ``(P, N, n)``
            [rad or m].
        joints: The failing joint of each problem ``(P,)``.
        at: The waypoint at which it fails ``(P,)``.
        settings: The plan's settings (its inverse-kinematics settings are used).
        bounds: ``(lower, upper)`` the free joints stay within [rad or m] (default: the
            joint limits).
        give_up: Stop a problem at the first waypoint where its tip leaves the recovery
            tolerances (its later rows keep that pose, so its error on the rest of the path
            still exceeds them): what a recoverable-or-not verdict needs, at less work.

    Returns:
        Configurations ``(P, N, n)``: the motion itself up to the failure, the recovery after.
    """
    cfg = PlanSettings() if settings is None else settings
    lock = np.asarray(joints, dtype=np.int64).ravel()
    start = np.asarray(at, dtype=np.int64).ravel()
    N = len(path.time)
    P = len(lock)
    out = np.array(Q, dtype=float) if Q.ndim == 3 else np.repeat(Q[None], P, axis=0)
    current = out[np.arange(P), start].copy()
    lost = np.zeros(P, dtype=bool)
    for k in range(1, N):
        live = np.flatnonzero((start < k) & ~lost)
        if live.size == 0:
            continue
        goals = path.goals.take(np.full(live.size, k))
        sol = solve_ik(arm, goals, current[live], locked=lock[live], settings=cfg.ik, bounds=bounds)
        current[live] = sol.q
        out[live, k] = sol.q
        if give_up:
            gone = live[
                (sol.position_error > cfg.recovery_tolerance)
                | (sol.orientation_error > cfg.recovery_orientation_tolerance)
            ]
            lost[gone] = True
            out[gone, k + 1 :] = current[gone, None]
    return out


def failure_waypoints(waypoints: int, failure_times: int) -> NDArray[np.int64]:
    """The waypoints of the failure times: ``failure_times`` evenly over a path of
    ``waypoints`` waypoints, its last one excluded (fewer when the path is shorter)."""
    T = min(failure_times, waypoints - 1)
    return np.unique(np.round(np.linspace(0, waypoints - 2, T)).astype(np.int64))


def _inject(
    arm: Arm,
    path: TipPath,
    Q: NDArray[np.float64],
    settings: PlanSettings,
    active: ActiveConstraints,
) -> Recovery:
    """Lock every joint at every failure time and measure the recovery."""
    N, n = Q.shape
    index = failure_waypoints(N, settings.failure_times)
    joints = np.repeat(np.arange(n), len(index))
    at = np.tile(index, n)
    bounds = (active.lower, active.upper)
    motions = recover(arm, path, Q, joints, at, settings=settings, bounds=bounds)
    err = np.zeros(len(joints))
    rot = np.zeros(len(joints))
    ok = np.ones(len(joints), dtype=bool)
    clear = np.ones(len(joints), dtype=bool)
    for p, k in enumerate(at):
        rest = motions[p, k + 1 :]
        _, ep, eo = tip_errors(arm, path.goals.take(np.arange(k + 1, N)), rest)
        err[p], rot[p] = float(ep.max()), float(eo.max())
        ok[p] = err[p] <= settings.recovery_tolerance and (
            rot[p] <= settings.recovery_orientation_tolerance
        )
        if ok[p] and active.clearance is not None:
            clear[p] = ok[p] = all(active.passes(q) for q in rest)
    shape = (n, len(index))
    return Recovery(
        index=index,
        times=path.time[index],
        locked_at=Q[index].T.copy(),
        error=err.reshape(shape),
        orientation_error=rot.reshape(shape),
        recoverable=ok.reshape(shape),
        clear=None if active.clearance is None else clear.reshape(shape),
    )


def measure_motion(
    arm: Arm,
    name: str,
    path: TipPath,
    Q: NDArray[np.float64],
    settings: PlanSettings,
    active: ActiveConstraints,
) -> Motion:
    """Measure a motion along ``path`` as a plan reports it: its tracking errors, worst case
    and critical joint, limit margins and clearance at every waypoint, and every joint locked
    at every failure time with the others finishing the path (whoever computed ``Q``).

    Args:
        arm: The arm.
        name: The motion's name in the report.
        path: The tip path.
        Q: The motion, one pose per waypoint, ``(N, n)`` [rad or m].
        settings: The failure times and recovery tolerances.
        active: The constraints a recovery keeps to and the clearance checked.
    """
    _, ep, eo = tip_errors(arm, path.goals, Q)
    w, crit = _worst_cases(arm, Q)
    margins = np.array([smallest_margin(arm, q) or 0.0 for q in Q])
    clear = None
    if active.clearance is not None:
        clear = np.array([active.passes(q) for q in Q])
    return Motion(name, Q, ep, eo, w, crit, margins, clear, _inject(arm, path, Q, settings, active))


def start_on_path(
    arm: Arm,
    path: TipPath,
    q: ArrayLike,
    *,
    settings: PlanSettings | None = None,
    active: ActiveConstraints | None = None,
) -> NDArray[np.float64]:
    """The pose nearest ``q`` (by inverse kinematics from it) that puts the tip on the path's
    first waypoint.

    Raises:
        PathNotFollowedError: when no such pose is found from ``q``.
    """
    cfg = PlanSettings() if settings is None else settings
    bounds = None if active is None else (active.lower, active.upper)
    q0 = np.asarray(q, dtype=float)[None]
    if bounds is not None:
        q0 = np.clip(q0, bounds[0], bounds[1])
    sol = solve_ik(arm, path.goals.take([0]), q0, settings=cfg.ik, bounds=bounds)
    if not sol.solved[0]:
        raise PathNotFollowedError(
            waypoint=0,
            waypoints=len(path.time),
            time=float(path.time[0]),
            target=tuple(float(v) for v in path.goals.values[0]),
            error=float(sol.position_error[0]),
        )
    return sol.q[0]


def plan_motion(
    arm: Arm,
    path: TipPath,
    q0: ArrayLike,
    *,
    settings: PlanSettings | None = None,
    constraints: Constraints | None = None,
    start: str = "given",
    recoverability: bool = False,
) -> PlanResult:
    """The planned and the minimum-norm motion along ``path`` from ``q0``, and their failure
    injections (and the motion planned for recoverability).

    Args:
        arm: The arm; its task says what the path's goals are.
        path: The tip path (:func:`circle_path`, :func:`line_path`, or a file).
        q0: The start pose [rad or m]; it is first moved onto the path's first waypoint
            (:func:`start_on_path`) when its tip is not there.
        settings: The plan's settings.
        constraints: The bounds (limit margins) both motions keep and, with collisions, the
            clearance they are checked for (``None``: the defaults of the pose search;
            :data:`ftarm.cell.constraints.UNCONSTRAINED` for the bare limits).
        start: How ``q0`` was chosen, for the report.
        recoverability: Also plan the motion that recovers from the most failures
            (:func:`ftarm.failure.recoverability.plan_recoverability`; its lanes and spacing
            from ``settings``). It takes several times as long as the other two.

    Returns:
        The :class:`PlanResult`.

    Raises:
        PathNotFollowedError: where the healthy arm cannot follow the path.
    """
    cfg = PlanSettings() if settings is None else settings
    if path.goals.task != arm.task:
        raise InvalidInputError(
            f"the path's goals are in task {path.goals.task.name}, the arm's task is "
            f"{arm.task.name}"
        )
    active = resolve(arm, constraints)
    q_start = start_on_path(arm, path, arm.check_q(q0), settings=cfg, active=active)
    motions = {
        name: _follow(arm, path, q_start, cfg, active, planned=name == "planned")
        for name in ("planned", "minimum_norm")
    }
    _check_followed(arm, path, motions, cfg)
    search = best = None
    if recoverability:
        # Imported here: the planner builds on this module's paths, settings and recover().
        from ftarm.failure.recoverability import plan_recoverability

        search = plan_recoverability(
            arm, path, q_start, settings=cfg, active=active, motions=[motions["planned"]]
        )
        best = measure_motion(arm, "recoverability", path, search.q, cfg, active)

    return PlanResult(
        info=arm.info(),
        path=path,
        start=start,
        settings=cfg,
        planned=measure_motion(arm, "planned", path, motions["planned"], cfg, active),
        minimum_norm=measure_motion(
            arm, "minimum_norm", path, motions["minimum_norm"], cfg, active
        ),
        constraints=active.describe(),
        recoverability=best,
        search=search,
    )


def _check_followed(
    arm: Arm, path: TipPath, motions: dict[str, NDArray[np.float64]], settings: PlanSettings
) -> None:
    """Raise where neither motion keeps the tip on the path: the healthy arm cannot follow it
    from this start (one motion alone may fail, e.g. the minimum-norm one at a joint limit)."""
    ik = settings.ik
    first = []
    for Q in motions.values():
        _, ep, eo = tip_errors(arm, path.goals, Q)
        bad = np.flatnonzero((ep > ik.position_tolerance) | (eo > ik.orientation_tolerance))
        if bad.size == 0:
            return
        first.append((int(bad[0]), float(ep[bad[0]])))
    k, error = max(first)
    raise PathNotFollowedError(
        waypoint=k,
        waypoints=len(path.time),
        time=float(path.time[k]),
        target=tuple(float(v) for v in path.goals.values[k]),
        error=error,
    )


@dataclass(frozen=True)
class PlanFile:
    """A plan read back from its JSON (``ROBOT_plan.json``), for showing it.

    Attributes:
        arm: The arm, in the plan's task and length.
        path: The path.
        planned: The planned motion ``(N, n)`` [rad or m].
        bounds: The bounds the motions kept (the limits narrowed by the limit margins).
        data: The whole JSON object.
    """

    arm: Arm
    path: TipPath
    planned: NDArray[np.float64] = field(repr=False)
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]] = field(repr=False)
    data: dict[str, Any] = field(repr=False)


def read_plan(path: str | Any, arm: Arm) -> PlanFile:
    """Read a plan's JSON (``ftarm plan --out``) for ``arm``.

    Raises:
        InvalidInputError: for a file that cannot be read, is not a plan's JSON, or is for
            another arm.
    """
    import json
    from pathlib import Path

    where = Path(path)
    try:
        data = json.loads(where.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InvalidInputError(f"cannot read the plan {where}: {exc}") from None
    need = ("robot", "joint_names", "task", "length", "path", "planned", "constraints")
    if not isinstance(data, dict) or any(k not in data for k in need):
        raise InvalidInputError(
            f"{where} is not a plan's JSON (it needs {', '.join(need)}); write one with "
            "'ftarm plan --out'"
        )
    if list(data["joint_names"]) != list(arm.joint_names):
        raise InvalidInputError(
            f"the plan {where} is for {data['robot']} ({', '.join(data['joint_names'])}); this "
            f"arm is {arm.name} ({', '.join(arm.joint_names)})"
        )
    if data.get("tip", arm.tip) != arm.tip:
        raise InvalidInputError(
            f"the plan {where} was made for the tip {data['tip']!r}; this arm's tip is "
            f"{arm.tip!r}: load the arm as the plan did (the same --tip, and --tool when the tip "
            "is ftarm_tool)"
        )
    here = arm.with_task(data["task"], data["length"])
    try:
        p = data["path"]
        tip_path = TipPath(
            np.asarray(p["time"], dtype=float),
            Goals.of(here.task, np.asarray(p["targets"], dtype=float)),
            str(p["kind"]),
            p.get("size"),
            None if p.get("centre") is None else tuple(p["centre"]),
        )
        planned = here.check_trajectory(np.asarray(data["planned"]["q"], dtype=float))
        margins = np.asarray(data["constraints"]["limit_margins"], dtype=float)
    except (KeyError, TypeError, ValueError) as exc:
        raise InvalidInputError(f"the plan {where} is malformed ({exc}); rewrite it") from None
    bounds = (here.kin.lower + margins, here.kin.upper - margins)
    return PlanFile(here, tip_path, planned, bounds, data)
