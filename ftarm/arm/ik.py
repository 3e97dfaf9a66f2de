r"""Inverse kinematics for batches: many tip goals, many starts, locked joints, all at once.

Every problem of a batch is solved by its own damped least-squares iteration (Levenberg-
Marquardt with Sugihara's damping, :math:`\lambda^2 = \tfrac12 \lVert e \rVert^2 + 10^{-9}`):

.. math::
    \Delta q = J^\top (J J^\top + \lambda^2 I)^{-1} e

on the unitless task Jacobian (linear rows divided by L, :mod:`ftarm.arm.tasks`) and the task
error :math:`e`: the tip position error over L and, when the task has angular rows, the
rotation vector of :math:`R R_t^\top` (world axes, as the Jacobian's angular rows). A locked
joint's column is zero, so it never moves; the other joints stay within their limits
(a joint held at a limit and pushed outward drops out of that step). The batch is iterated
together, with the compiled kinematics of :meth:`ftarm.arm.arm.Arm.tip_kinematics` (tip placements
and
Jacobians in one pass), and shrinks as problems converge or stall. Each
problem's arithmetic is its own, so its answer does not depend on the rest of the batch.

Goals are tip positions for a task of linear rows only (``planar``, ``position``, ``x,z``, ...)
and tip poses for a task with all three angular rows (``pose``): :func:`goal_columns` names
them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.arm.tasks import ROW_NAMES, TaskSpace
from ftarm.exceptions import InvalidInputError

#: Names of the orientation columns of a pose goal [rad] (roll-pitch-yaw, ``Rz Ry Rx``).
ORIENTATION_COLUMNS = ("roll", "pitch", "yaw")

#: Default tolerances of a solved problem: tip position [m] and orientation [rad].
POSITION_TOLERANCE = 1e-4
ORIENTATION_TOLERANCE = 1e-3

#: A solved problem iterates on until its errors are within this share of the tolerances
#: (or it stalls), so that its solution lies well inside them.
POLISH = 1e-3


def goal_columns(task: TaskSpace) -> tuple[str, ...]:
    """The columns of a goal in ``task``: its linear rows, then roll, pitch, yaw if it has
    angular rows.

    Raises:
        InvalidInputError: for a task with some but not all angular rows (a part of an
            orientation is not a goal a tip can be given).
    """
    linear = tuple(ROW_NAMES[i] for i in task.rows if i < 3)
    angular = [i for i in task.rows if i >= 3]
    if angular and len(angular) != 3:
        raise InvalidInputError(
            f"task {task.name!r} holds part of the orientation ({', '.join(task.row_names)}); "
            "tip goals need linear rows only (planar, position, x,z, ...) or all three angular "
            "rows (pose)"
        )
    return linear + (ORIENTATION_COLUMNS if angular else ())


@dataclass(frozen=True)
class Goals:
    """Tip goals in a task space: positions of its linear rows, and rotations for a pose task.

    Attributes:
        task: The task space.
        values: The goals as given, ``(B, d)`` in :func:`goal_columns` order [m, rad].
        position: The linear rows' goal values ``(B, k)`` [m].
        rotation: Goal rotations ``(B, 3, 3)`` (world frame), or ``None`` without angular rows.
    """

    task: TaskSpace
    values: NDArray[np.float64] = field(repr=False)
    position: NDArray[np.float64] = field(repr=False)
    rotation: NDArray[np.float64] | None = field(repr=False)

    @classmethod
    def of(cls, task: TaskSpace, values: ArrayLike) -> Goals:
        """Goals from values in :func:`goal_columns` order (one row per goal).

        Raises:
            InvalidInputError: for the wrong number of columns or values that are not finite.
        """
        columns = goal_columns(task)
        arr = np.atleast_2d(np.asarray(values, dtype=float))
        if arr.ndim != 2 or arr.shape[1] != len(columns):
            raise InvalidInputError(
                f"goals in task {task.name!r} have {len(columns)} values "
                f"({', '.join(columns)}), got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidInputError("goals must be finite numbers")
        k = sum(1 for i in task.rows if i < 3)
        rotation = None
        if len(columns) > k:
            rotation = rpy_matrices(arr[:, k:])
        return cls(task, arr, arr[:, :k].copy(), rotation)

    def __len__(self) -> int:
        return int(self.values.shape[0])

    def take(self, index: ArrayLike) -> Goals:
        """The goals at ``index`` (an index array or a mask)."""
        idx = np.asarray(index)
        rot = None if self.rotation is None else self.rotation[idx]
        return Goals(self.task, self.values[idx], self.position[idx], rot)

    def repeat(self, count: int) -> Goals:
        """Each goal ``count`` times in a row (goal 0, goal 0, ..., goal 1, ...)."""
        return self.take(np.repeat(np.arange(len(self)), count))


def rpy_matrices(rpy: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices ``Rz(yaw) Ry(pitch) Rx(roll)`` of roll-pitch-yaw rows ``(B, 3)`` [rad]
    (Pinocchio's ``rpy.rpyToMatrix``)."""
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_euler("xyz", np.asarray(rpy, dtype=float)).as_matrix())


def rotation_vectors(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vectors ``(B, 3)`` [rad] of rotation matrices ``(B, 3, 3)`` (``log3``)."""
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_matrix(R).as_rotvec()).reshape(-1, 3)


@dataclass(frozen=True)
class IKSettings:
    """How hard and how precisely each problem is solved.

    Attributes:
        iterations: Largest number of iterations per problem.
        position_tolerance: Largest tip position error of a solved problem [m].
        orientation_tolerance: Largest tip orientation error of a solved problem [rad]
            (pose tasks only).
        max_step: Largest joint step per iteration (the norm of the unitless step: rad, or
            L m for prismatic joints).
        patience: A problem whose error has not fallen by 0.1 % in this many iterations
            stops: it has stalled.
        wrap: Let a revolute joint whose limits span a whole turn (``[-pi, pi]``) pass
            through its limit, coming back in at the other end. Each configuration stays
            within the limits, but two successive ones may lie a turn apart, so this is for
            where the arm can be (reach), not for how it moves there (paths).
    """

    iterations: int = 100
    position_tolerance: float = POSITION_TOLERANCE
    orientation_tolerance: float = ORIENTATION_TOLERANCE
    max_step: float = 0.5
    patience: int = 12
    wrap: bool = False

    def __post_init__(self) -> None:
        if self.iterations < 1:
            raise InvalidInputError(f"iterations must be at least 1, got {self.iterations}")
        for name in ("position_tolerance", "orientation_tolerance", "max_step"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidInputError(f"{name} must be a positive number, got {value}")
        if self.patience < 1:
            raise InvalidInputError(f"patience must be at least 1, got {self.patience}")


@dataclass(frozen=True)
class IKSolution:
    """The solutions of a batch of problems.

    Attributes:
        q: The configurations reached ``(B, n)`` [rad or m]: the last iterate of a solved
            problem, the iterate with the smallest error of an unsolved one.
        position_error: Tip position error ``(B,)`` [m] (over the task's linear rows).
        orientation_error: Tip orientation error ``(B,)`` [rad] (0 without angular rows).
        solved: Whether both errors are within the tolerances ``(B,)``.
        iterations: Iterations run per problem ``(B,)``.
    """

    q: NDArray[np.float64] = field(repr=False)
    position_error: NDArray[np.float64] = field(repr=False)
    orientation_error: NDArray[np.float64] = field(repr=False)
    solved: NDArray[np.bool_] = field(repr=False)
    iterations: NDArray[np.int64] = field(repr=False)


def tip_errors(
    arm: Arm, goals: Goals, Q: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Task errors of configurations ``(B, n)`` against goals (:func:`placement_errors`)."""
    R, p, _ = arm.tip_kinematics(Q, method="compiled")
    return placement_errors(goals, R, p)


def placement_errors(
    goals: Goals, R: NDArray[np.float64], p: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Task errors of tip placements (rotations ``(B, 3, 3)``, positions ``(B, 3)`` [m]).

    Returns:
        ``(e, position, orientation)``: ``e (B, m)`` is unitless in task row order (the
        position error over L, then the rotation vector of ``R R_goal^T`` [rad]);
        ``position (B,)`` [m] and ``orientation (B,)`` [rad] are the errors' norms.
    """
    from ftarm._kernels.dls import task_errors

    task = goals.task
    linear = np.array([i for i in task.rows if i < 3], dtype=np.int64)
    angular = goals.rotation is not None
    goal_R = goals.rotation if goals.rotation is not None else _NO_ROTATION
    return task_errors(
        np.ascontiguousarray(R),
        np.ascontiguousarray(p),
        np.ascontiguousarray(goals.position),
        np.ascontiguousarray(goal_R),
        linear,
        float(task.length),
        angular,
    )


_NO_ROTATION = np.zeros((0, 3, 3))


def solve_ik(
    arm: Arm,
    goals: Goals,
    Q0: ArrayLike,
    *,
    locked: ArrayLike | None = None,
    settings: IKSettings | None = None,
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> IKSolution:
    """Solve a batch of inverse-kinematics problems, one per row of ``Q0``.

    Args:
        arm: The arm; its task space says which tip quantities are goals.
        goals: One goal per problem (``len(goals) == len(Q0)``), in the arm's task.
        Q0: Start configurations ``(B, n)`` [rad or m], within the bounds; a locked joint's
            start value is its locked value (which need not lie within them).
        locked: The locked joint of each problem ``(B,)`` (an index, or -1 for none); default
            none.
        settings: Iterations and tolerances.
        bounds: ``(lower, upper)`` each ``(n,)`` [rad or m] the free joints stay within
            (default: the joint limits; narrower ones keep limit margins).

    Returns:
        The :class:`IKSolution`.
    """
    from ftarm._kernels.dls import dls_steps

    cfg = IKSettings() if settings is None else settings
    Q = np.array(Q0, dtype=float, copy=True)
    if Q.ndim != 2 or Q.shape[1] != arm.n or len(goals) != Q.shape[0]:
        raise InvalidInputError(
            f"one start (n = {arm.n}) per goal is needed, got starts {Q.shape} for {len(goals)} "
            "goals"
        )
    B = Q.shape[0]
    lock = np.full(B, -1, dtype=np.int64) if locked is None else np.asarray(locked, np.int64)
    best_q = Q.copy()
    pos_err = np.full(B, np.inf)
    rot_err = np.full(B, np.inf)
    best_norm = np.full(B, np.inf)
    since = np.zeros(B, dtype=np.int64)
    iters = np.zeros(B, dtype=np.int64)
    solved = np.zeros(B, dtype=bool)
    active = np.arange(B)
    kin = arm.kin
    lower, upper = (kin.lower, kin.upper) if bounds is None else bounds
    lower, upper = np.ascontiguousarray(lower, float), np.ascontiguousarray(upper, float)
    full_turn = ~kin.prismatic & (upper - lower >= 2 * math.pi - 1e-9)
    limited = np.ascontiguousarray(~kin.continuous & ~(cfg.wrap & full_turn))
    unit = np.where(kin.prismatic, arm.length, 1.0)
    tol_p, tol_o = cfg.position_tolerance, cfg.orientation_tolerance
    ga = goals
    for it in range(cfg.iterations + 1):
        R, p, J6 = arm.tip_kinematics(Q[active], method="compiled")
        e, ep, eo = placement_errors(ga, R, p)
        norm = np.sqrt(np.einsum("ij,ij->i", e, e))
        prev = best_norm[active]
        since[active] = np.where(norm < prev * (1 - 1e-3), 0, since[active] + 1)
        improved = norm < prev
        where = active[improved]
        best_q[where] = Q[where]
        pos_err[where], rot_err[where], best_norm[where] = (
            ep[improved],
            eo[improved],
            norm[improved],
        )
        solved[active[(ep <= tol_p) & (eo <= tol_o)]] = True
        # Polish a solution to POLISH of the tolerance (a few quadratic steps), so that a
        # witness is well inside it.
        done = (ep <= POLISH * tol_p) & (eo <= POLISH * tol_o)
        keep = ~done & (since[active] < cfg.patience)
        if it == cfg.iterations or not keep.any():
            break
        if not keep.all():
            active, e, J6 = active[keep], e[keep], J6[keep]
            ga = ga.take(np.flatnonzero(keep))
        iters[active] += 1
        J = np.ascontiguousarray(arm.task.apply(J6, kin.prismatic))
        Qa = np.ascontiguousarray(Q[active])
        dls_steps(J, e, lock[active], Qa, lower, upper, limited, unit, cfg.max_step)
        Q[active] = Qa
    return IKSolution(best_q, pos_err, rot_err, solved, iters)
