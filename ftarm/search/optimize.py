r"""The best nominal pose: maximise the dexterity left after the worst joint failure.

The objective is a max-min, :math:`\max_q \min_f g_f(q)`. It is not smooth where the
critical joint changes, and that is where optima sit, so a gradient method on ``min`` stalls.
ftarm searches in two stages:

1. **Global**: scrambled Sobol poses within the joint limits, measured in batches.
2. **Local**: from the best distinct seeds, SLSQP on the epigraph form
   :math:`\max_{q,t} t` subject to :math:`g_f(q) \ge t` for every f, within the joint limits,
   with analytic gradients of the singular values (:mod:`ftarm.measures.gradients`,
   :mod:`ftarm.measures.kinematics`).

With a target, the tip must reach a position (or pose). The seeds then come from damped
least-squares inverse kinematics started from Sobol poses, and the equality constraints join
the local stage.

A pose a real cell can use (:mod:`ftarm.cell.constraints`): by default every joint keeps a margin
from its limits (the bounds are narrowed), and every tested pair of the collision model
(:mod:`ftarm.cell.collision`: the arm itself and its cell) stays a clearance apart. The global
stage keeps only seeds that pass the clearance test; the local stage adds one smooth
inequality per pair, with analytic gradients. The result is re-checked on the exact meshes.

The work plan (how many samples and seeds) follows from a unitless effort alone, not from a
clock, so a run is deterministic for a given seed and effort; the seconds it took are
reported. The value is confirmed at the end by recomputing it from scratch, with a fresh arm
and one SVD per locked joint.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ftarm._threads import serial
from ftarm.arm.arm import Arm, SobolPoints
from ftarm.arm.structure import Structure, structural_check
from ftarm.arm.tasks import resolve_task
from ftarm.cell.constraints import SLACK, ActiveConstraints, Constraints, resolve
from ftarm.cell.obstacles import DEFAULT_FLOOR
from ftarm.defaults import DEFAULT_EFFORT, MAX_EFFORT
from ftarm.exceptions import InvalidInputError, NoFeasiblePoseError, SizeLimitError
from ftarm.measures.locked import (
    DEFAULT_MAX_SUBSETS,
    FaultTolerance,
    fault_tolerance,
    ideal_worst_case,
)
from ftarm.search.objectives import Objective, get_objective

#: Global samples and local seeds per unit of effort (local seeds for an arm of up to
#: :data:`REFERENCE_JOINTS` joints; see :func:`work_plan`).
SAMPLES_PER_EFFORT = 32768
STARTS_PER_EFFORT = 32

#: Arms with more joints than this get proportionally fewer local runs per unit of effort.
REFERENCE_JOINTS = 7

#: Maximum SLSQP iterations per local run.
LOCAL_MAXITER = 200

#: ``Convergence.status`` when no search was run: the objective is 0 at every pose (a
#: structurally intolerant joint, no redundancy, or an arm that never spans the task).
NO_SEARCH = -1

#: With a clearance, the global pool holds this many candidates per local seed (they are
#: tested best first until enough seeds pass).
POOL_PER_START = 64

#: Violation of the tip-box inequalities (unitless) the local stage accepts: SLSQP's own
#: tolerance. Callers shrink the box by more than this so the tip stays in the real one.
BOX_TOL = 1e-9

#: Poses drawn to find a first clear seed when none of the pool is clear.
FEASIBILITY_TRIES = 4096

ProgressCallback = Callable[[str, int, int], None]


@dataclass(frozen=True)
class TipBox:
    """A region the tip must stay in during the local stage: an axis-aligned box, and
    optionally a tool orientation held within a tolerance (the workspace map's cells).

    Attributes:
        lower: Lower corner of the box, base frame, ``(3,)`` [m].
        upper: Upper corner, ``(3,)`` [m].
        rotation: The tool orientation to hold ``(3, 3)``, or ``None`` for any orientation.
        tolerance: Largest rotation angle from ``rotation`` [rad].
    """

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    rotation: NDArray[np.float64] | None = None
    tolerance: float = 0.0

    def contains(self, R: NDArray[np.float64], p: NDArray[np.float64], slack: float = 0.0) -> bool:
        """Whether the tip pose ``(R, p)`` is in the box (and within the angle), up to
        ``slack`` [m, rad]."""
        inside = bool(np.all(p >= self.lower - slack) and np.all(p <= self.upper + slack))
        if inside and self.rotation is not None:
            angle = float(np.linalg.norm(pin.log3(self.rotation.T @ R)))
            inside = angle <= self.tolerance + slack
        return inside


@dataclass(frozen=True)
class Convergence:
    """How the local search converged.

    Attributes:
        status: SLSQP's exit mode (0 = converged), or :data:`NO_SEARCH` (-1).
        message: SLSQP's message, or why no search was run.
        iterations: SLSQP iterations of the winning run.
        constraint_residual: Largest violation of the joint limits, of the epigraph constraints
            and, with a target, of the tip constraints (unitless), at the returned pose.
        optimality_residual: Norm of the smallest convex combination of the active constraint
            gradients, projected off active joint limits and target constraints (per rad or m):
            0 at a Clarke-stationary point of the max-min.
        active: Subsets whose locked value is within 1e-6 of the minimum (joint indices).
        local_runs: Number of local runs made.
        samples: Number of global samples measured.
    """

    status: int
    message: str
    iterations: int
    constraint_residual: float
    optimality_residual: float
    active: tuple[tuple[int, ...], ...]
    local_runs: int
    samples: int


@dataclass(frozen=True)
class PoseResult:
    """The best pose found, how the search converged and how the value was confirmed.

    Attributes:
        info: Identity keys (robot, tip, task, length, joint_names).
        objective: The objective's name.
        q: The best configuration [rad or m].
        value: The objective at ``q`` [``unit``].
        measures: The fault-tolerance measures at ``q``.
        seconds: Wall-clock time of the search [s].
        effort: The effort of the search (unitless; see :func:`optimize_pose`).
        seed: The seed.
        convergence: The local search's report.
        confirmed_value: The objective recomputed from scratch (fresh arm, one SVD per subset).
        target: The tip target (position [m], optionally roll-pitch-yaw [rad]) or ``None``.
        tip_error: Distance from the target position [m] and, with an orientation, the
            rotation angle to it [rad]; ``None`` without a target.
        start_values: The value reached from each local seed, best first.
        cell: What the pose means in its cell
        (:meth:`ftarm.cell.constraints.ActiveConstraints.report`):
            ``min_distance`` [m] and ``closest_pair`` on the exact meshes, ``witness_points``,
            ``limit_margin`` (smallest joint margin) [rad or m], ``tip_position`` [m], the
            ``clearance_check`` verdict and the ``constraints`` used.
        structure: The structural test run before the search (:mod:`ftarm.arm.structure`).
        unit: The unit of ``value``: ``"unitless"``, or ``"m/s"`` / ``"rad/s"`` for the
            velocity-capacity objective.
        critical: The joints of the subset that minimises the objective at ``q`` (from the
            confirmation); for an objective other than ``worst-case`` it may differ from the
            measures' ``critical_subset``. Empty when no search was run.
    """

    info: dict[str, Any]
    objective: str
    q: NDArray[np.float64]
    value: float
    measures: FaultTolerance
    seconds: float
    effort: float
    seed: int
    convergence: Convergence
    confirmed_value: float
    target: tuple[float, ...] | None
    tip_error: tuple[float, ...] | None
    start_values: tuple[float, ...]
    cell: dict[str, Any]
    structure: Structure | None = None
    unit: str = "unitless"
    critical: tuple[int, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON form: identity keys, ``q``, ``objective``, ``value`` (in ``unit``), ``unit``,
        ``seconds``, the convergence report, the confirmation and the measures' keys."""
        c = self.convergence
        out: dict[str, Any] = {
            **self.info,
            "q": self.q.tolist(),
            "objective": self.objective,
            "value": self.value,
            "unit": self.unit,
            "seconds": self.seconds,
            "effort": self.effort,
            "seed": self.seed,
            "convergence": {
                "status": c.status,
                "message": c.message,
                "iterations": c.iterations,
                "constraint_residual": c.constraint_residual,
                "optimality_residual": c.optimality_residual,
                "active": [list(a) for a in c.active],
                "local_runs": c.local_runs,
                "samples": c.samples,
            },
            "confirmed_value": self.confirmed_value,
            "objective_critical": [self.info["joint_names"][j] for j in self.critical],
            "confirmation_error": abs(self.confirmed_value - self.value),
            "target": None if self.target is None else list(self.target),
            "tip_error": None if self.tip_error is None else list(self.tip_error),
            "start_values": list(self.start_values),
            **self.cell,
        }
        if self.structure is not None:
            out.update(self.structure.to_dict())
        out.update(self.measures.to_dict(self.info["joint_names"]))
        task = resolve_task(",".join(self.info["task_rows"]), self.info["length"])
        out["worst_case_physical"] = task.physical(float(self.measures.worst_case))
        return out


class SearchProblem:
    """The epigraph problem for one arm, objective and (optional) target."""

    def __init__(
        self,
        arm: Arm,
        objective: Objective,
        failures: int,
        target: NDArray[np.float64] | None,
        max_subsets: int,
        active: ActiveConstraints,
        box: TipBox | None = None,
    ) -> None:
        self.arm = arm
        self.box = box
        self._tip_cache: tuple[Any, ...] | None = None
        self.active = active
        self.lower = active.lower
        self.upper = active.upper
        self.clearance = active.clearance
        self.objective = objective
        self.failures = failures
        self.target = target
        self.max_subsets = max_subsets
        if target is not None and len(target) == 6:
            self.target_rotation: NDArray[np.float64] | None = pin.rpy.rpyToMatrix(*target[3:])
        else:
            self.target_rotation = None
        self._cache: dict[bytes, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}

    def values(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._eval(q)[0]

    def _eval(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        key = q.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        J, dJ = self.arm.jacobian_derivatives(q)
        ft = fault_tolerance(J, self.failures, max_subsets=self.max_subsets, method="compiled")
        vals, grad = self.objective.values_and_gradients_at(q, J, dJ, ft)
        self._cache = {key: (vals, grad)}
        return vals, grad

    def tip_residual(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Tip error: position / L (unitless) and, with an orientation, log3 [rad]."""
        assert self.target is not None
        R, p = self.arm.tip_pose(q)
        res = (p - self.target[:3]) / self.arm.length
        if self.target_rotation is not None:
            res = np.concatenate((res, pin.log3(self.target_rotation.T @ R)))
        return res

    def _tip(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """Tip rotation, position and spatial Jacobian at ``q`` (the last one is cached: the
        box constraints and their gradients ask for the same pose)."""
        key = q.tobytes()
        if self._tip_cache is None or self._tip_cache[0] != key:
            R, p = self.arm.tip_pose(q)
            self._tip_cache = (key, R, p, self.arm.spatial_jacobian(q))
        return self._tip_cache[1:]

    def box_margins(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The tip-in-box inequalities (``>= 0`` inside): ``(p - lower) / L``, ``(upper - p) /
        L`` and, with an orientation, ``(tolerance^2 - angle^2)`` [rad^2]."""
        box = self.box
        assert box is not None
        R, p, _ = self._tip(q)
        L = self.arm.length
        out = np.concatenate(((p - box.lower) / L, (box.upper - p) / L))
        if box.rotation is not None:
            e = pin.log3(box.rotation.T @ R)
            out = np.append(out, box.tolerance**2 - float(e @ e))
        return out

    def box_margins_jacobian(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Derivatives of :meth:`box_margins` with respect to ``q``."""
        box = self.box
        assert box is not None
        R, _, J6 = self._tip(q)
        rows = J6[:3] / self.arm.length
        out = np.vstack((rows, -rows))
        if box.rotation is not None:
            E = box.rotation.T @ R
            e = pin.log3(E)
            out = np.vstack((out, -2.0 * e @ pin.Jlog3(E) @ R.T @ J6[3:]))
        return out

    def tip_residual_jacobian(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        J6 = self.arm.spatial_jacobian(q)
        rows = J6[:3] / self.arm.length
        if self.target_rotation is not None:
            R, _ = self.arm.tip_pose(q)
            E = self.target_rotation.T @ R
            rows = np.vstack((rows, pin.Jlog3(E) @ R.T @ J6[3:]))
        return rows


def _parse_target(arm: Arm, target: ArrayLike | None) -> NDArray[np.float64] | None:
    if target is None:
        return None
    t = np.asarray(target, dtype=float).ravel()
    if t.shape not in ((3,), (6,)) or not np.all(np.isfinite(t)):
        raise InvalidInputError(
            "`target` must be x,y,z [m] or x,y,z,roll,pitch,yaw [m, rad], finite numbers",
            parameter="target",
        )
    if float(np.max(np.abs(t))) > 1e6:  # the residuals of such a target overflow
        raise InvalidInputError(
            f"`target` {t.tolist()} is over 1e6 m or rad from the base: out of any arm's reach",
            parameter="target",
        )
    return t


def _ik_seeds(
    problem: SearchProblem, starts: NDArray[np.float64], iterations: int = 60
) -> list[NDArray[np.float64]]:
    """Damped least-squares IK from each start; keep those that reach the target."""
    out = []
    for q0 in starts:
        q = q0.copy()
        for _ in range(iterations):
            r = problem.tip_residual(q)
            if np.linalg.norm(r) < 1e-10:
                break
            A = problem.tip_residual_jacobian(q)
            step = A.T @ np.linalg.solve(A @ A.T + 1e-4 * np.eye(len(r)), r)
            q = np.clip(q - step, problem.lower, problem.upper)
        if np.linalg.norm(problem.tip_residual(q)) < 1e-6 and problem.active.passes(q):
            out.append(q)
    return out


def _distinct_best(
    Q: NDArray[np.float64],
    values: NDArray[np.float64],
    count: int,
    span: NDArray[np.float64],
    active: ActiveConstraints | None,
) -> list[NDArray[np.float64]]:
    """The ``count`` best poses that pass the clearance test (with ``active``), skipping any
    within 5 % of the range of a better one."""
    chosen: list[NDArray[np.float64]] = []
    for i in np.argsort(-values, kind="stable"):
        q = Q[i]
        if all(np.max(np.abs(q - c) / span) > 0.05 for c in chosen) and (
            active is None or active.passes(q)
        ):
            chosen.append(q)
            if len(chosen) == count:
                break
    return chosen


def local_search(
    problem: SearchProblem, q0: NDArray[np.float64]
) -> tuple[NDArray[np.float64], float, Any]:
    """SLSQP from ``q0`` with the clearance pairs near it; again with all pairs if a pair
    outside them ends violated. Returns ``(q, value, scipy result)``."""
    clearance = problem.clearance
    if clearance is None:
        return _slsqp(problem, q0)
    clearance.focus(q0)
    try:
        q, value, res = _slsqp(problem, q0)
        if not clearance.passes(q):  # a pair outside the focus came close: every pair
            clearance.focus(None)
            q, value, res = _slsqp(problem, q0)
            if not clearance.passes(q):
                return q0, float(np.min(problem.values(q0))), res
    finally:
        clearance.focus(None)
    return q, value, res


def _slsqp(
    problem: SearchProblem, q0: NDArray[np.float64]
) -> tuple[NDArray[np.float64], float, Any]:
    """SLSQP on the epigraph form from ``q0``; returns ``(q, value, scipy result)``."""
    from scipy.optimize import minimize

    arm = problem.arm
    n = arm.n
    t0 = float(np.min(problem.values(q0)))
    x0 = np.concatenate((q0, [t0]))
    bounds = [(lo, hi) for lo, hi in zip(problem.lower, problem.upper, strict=True)]
    bounds.append((0.0, None))

    def fun(x: NDArray[np.float64]) -> float:
        return -float(x[-1])

    def jac(x: NDArray[np.float64]) -> NDArray[np.float64]:
        g = np.zeros(n + 1)
        g[-1] = -1.0
        return g

    def cons(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return problem.values(x[:n]) - x[-1]

    def cons_jac(x: NDArray[np.float64]) -> NDArray[np.float64]:
        _, grad = problem._eval(np.ascontiguousarray(x[:n]))
        return np.hstack((grad, -np.ones((grad.shape[0], 1))))

    constraints: list[dict[str, Any]] = [{"type": "ineq", "fun": cons, "jac": cons_jac}]
    clearance = problem.clearance
    if clearance is not None:
        constraints.append(
            {
                "type": "ineq",
                "fun": lambda x: clearance.evaluate(x[:n])[0],
                "jac": lambda x: np.hstack(
                    (clearance.evaluate(x[:n])[1], np.zeros((clearance.size, 1)))
                ),
            }
        )
    box = problem.box
    if box is not None:
        rows = 6 if box.rotation is None else 7
        constraints.append(
            {
                "type": "ineq",
                "fun": lambda x: problem.box_margins(x[:n]),
                "jac": lambda x: np.hstack(
                    (problem.box_margins_jacobian(x[:n]), np.zeros((rows, 1)))
                ),
            }
        )
    if problem.target is not None:
        constraints.append(
            {
                "type": "eq",
                "fun": lambda x: problem.tip_residual(x[:n]),
                "jac": lambda x: np.hstack(
                    (
                        problem.tip_residual_jacobian(x[:n]),
                        np.zeros((3 if problem.target_rotation is None else 6, 1)),
                    )
                ),
            }
        )
    res = minimize(
        fun,
        x0,
        jac=jac,
        method="SLSQP",
        bounds=bounds,
        constraints=constraints,
        options={"maxiter": LOCAL_MAXITER, "ftol": 1e-12},
    )
    q = np.clip(res.x[:n], problem.lower, problem.upper)
    if problem.target is not None and np.linalg.norm(problem.tip_residual(q)) > 1e-6:
        return q0, t0, res
    if clearance is not None and np.min(clearance.evaluate(q)[0], initial=0.0) < -0.5 * SLACK:
        return q0, t0, res  # the pairs in focus are violated: keep the seed
    seed_inside = True
    if box is not None:
        seed_inside = bool(np.all(problem.box_margins(q0) >= -BOX_TOL))
        if not np.all(problem.box_margins(q) >= -BOX_TOL):
            return q0, t0, res  # the caller tests the seed (it may lie outside the box)
    value = float(np.min(problem.values(q)))
    if value < t0 and seed_inside:  # never return worse than a feasible seed
        return q0, t0, res
    return q, value, res


def _optimality(
    problem: SearchProblem, q: NDArray[np.float64], value: float
) -> tuple[float, tuple[int, ...]]:
    """KKT residual of the max-min at q (see :class:`Convergence`) and the active subsets."""
    from scipy.optimize import nnls

    vals, grad = problem._eval(q)
    tol = 1e-6 * max(1.0, abs(value))
    active = np.flatnonzero(vals <= value + tol)
    G = grad[active]  # (a, n)
    arm = problem.arm
    span = arm.kin.upper - arm.kin.lower
    at_bound = (q <= problem.lower + 1e-7 * span) | (q >= problem.upper - 1e-7 * span)
    keep = ~at_bound
    G = G[:, keep]
    C = np.zeros((0, int(keep.sum())))
    if problem.clearance is not None:
        c, dc = problem.clearance.evaluate(q)
        C = dc[c <= 1e-7][:, keep]  # active clearance constraints (m per rad or m)
    if problem.box is not None:
        b = problem.box_margins(q)
        C = np.vstack((C, problem.box_margins_jacobian(q)[b <= 1e-7][:, keep]))
    if problem.target is not None and G.shape[1]:
        A = problem.tip_residual_jacobian(q)[:, keep]
        # Remove the components the target constraints can absorb.
        basis, _, _ = np.linalg.svd(A.T, full_matrices=False)
        G = G - (G @ basis) @ basis.T
        C = C - (C @ basis) @ basis.T
    if G.shape[1] == 0:
        return 0.0, tuple(int(a) for a in active)
    # KKT of max t s.t. g_f >= t, c_k >= 0: sum_f lam_f grad g_f + sum_k mu_k grad c_k = 0,
    # lam, mu >= 0, sum lam = 1.
    w = 1e3 * max(1.0, float(np.max(np.abs(G))))
    M = np.vstack(
        (
            np.hstack((G.T, C.T)),
            np.concatenate((w * np.ones(len(active)), np.zeros(len(C))))[None, :],
        )
    )
    rhs = np.concatenate((np.zeros(G.shape[1]), [w]))
    sol, _ = nnls(M, rhs)
    scale = max(sol[: len(active)].sum(), 1e-300)
    residual = (G.T @ sol[: len(active)] + C.T @ sol[len(active) :]) / scale
    return float(np.linalg.norm(residual)), tuple(int(a) for a in active)


def _global_stage(
    problem: SearchProblem,
    points: SobolPoints,
    samples: int,
    pool: int,
    progress: ProgressCallback | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The best ``pool`` of ``samples`` Sobol poses and their objective values.

    The samples stream in chunks and only a bounded pool of the best is kept, so memory does
    not grow with the effort.
    """
    arm = problem.arm
    best_Q = np.empty((0, arm.n))
    best_v = np.empty(0)
    chunk = 4096
    for i in range(0, samples, chunk):
        # Within the bounds narrowed by the limit margin (problem.lower, problem.upper).
        Q = points.draw(min(chunk, samples - i), problem.lower, problem.upper)
        J = arm.jacobians(Q, method="compiled")
        ft = fault_tolerance(
            J,
            problem.failures,
            max_subsets=problem.max_subsets,
            method="compiled",
            directions=False,
        )
        v = np.min(problem.objective.values_at(Q, J, ft), axis=-1)
        best_Q = np.concatenate((best_Q, Q))
        best_v = np.concatenate((best_v, v))
        if len(best_v) > pool:
            keep = np.argsort(-best_v, kind="stable")[:pool]
            best_Q, best_v = best_Q[keep], best_v[keep]
        if progress is not None:
            progress("global", min(i + chunk, samples), samples)
    return best_Q, best_v


def work_plan(effort: float, n: int) -> tuple[int, int]:
    """Global samples and local runs for an effort and an arm of ``n`` joints.

    ``max(256, 32768 * effort)`` samples and ``max(4, round(32 * effort * min(1, 7 / n)))``
    local runs. A sample costs little more with ``n`` (the compiled kernels: 10 us at n = 7,
    34 us at n = 40), but a local run's SLSQP iterations grow about as ``n`` (about 20 at
    n = 7, 190 at n = 40) and each costs more, so beyond 7 joints the runs shrink as ``7 / n``:
    the local effort (runs times iterations) stays about constant and the search time grows
    about linearly with ``n`` (``scripts/bench/bench_optimize.py`` measures n = 7 to 40).
    """
    samples = int(max(256, SAMPLES_PER_EFFORT * effort))
    scale = min(1.0, REFERENCE_JOINTS / n)
    starts = int(max(4, round(STARTS_PER_EFFORT * effort * scale)))
    return samples, starts


def check_search(
    arm: Arm,
    *,
    objective: str | Objective = "worst-case",
    failures: int = 1,
    effort: float = DEFAULT_EFFORT,
    target: ArrayLike | None = None,
    max_subsets: int = DEFAULT_MAX_SUBSETS,
) -> tuple[Objective, NDArray[np.float64] | None]:
    """Check the inputs of :func:`optimize_pose` without searching (cheap: no compiled kernel).

    Returns:
        The objective and the target as an array (or ``None``).

    Raises:
        InvalidInputError: for an unknown objective, a bad number of failures, too many
            subsets, an effort that is not a positive number, or a malformed target.
    """
    chosen = get_objective(objective, failures, arm)
    if not (isinstance(effort, (int, float)) and math.isfinite(effort) and effort > 0):
        raise InvalidInputError(
            f"`effort` must be a positive number, got {effort!r}", parameter="effort"
        )
    if effort > MAX_EFFORT:
        raise SizeLimitError(
            f"an `effort` of {effort:g} is over the cap of {MAX_EFFORT:g} (about a day of work); "
            "run several searches with different seeds instead",
            parameter="effort",
            value=float(effort),
            limit=MAX_EFFORT,
        )
    fault_tolerance(np.zeros((arm.m, arm.n)), failures, max_subsets=max_subsets, method="direct")
    return chosen, _parse_target(arm, target)


def optimize_pose(
    arm: Arm,
    *,
    objective: str | Objective = "worst-case",
    failures: int = 1,
    target: ArrayLike | None = None,
    seed: int = 0,
    effort: float = DEFAULT_EFFORT,
    max_subsets: int = DEFAULT_MAX_SUBSETS,
    constraints: Constraints | None = None,
    progress: ProgressCallback | None = None,
) -> PoseResult:
    """Search the configuration that maximises the worst-case locked dexterity.

    Args:
        arm: The arm and its task space.
        objective: An :class:`ftarm.search.objectives.Objective`, or its name: ``"worst-case"``
            (min over failures of the locked dexterity), ``"index"`` (the same divided by
            sigma_1, scale-free), ``"relative-manipulability"`` (min over joints of
            sqrt(N_f)) or ``"velocity-capacity"`` (min over joints of the tool speed left in
            every direction, m/s, from the arm's velocity limits).
        failures: Joints locked at once.
        target: Tip target: ``x, y, z`` [m] or ``x, y, z, roll, pitch, yaw`` [m, rad] in the
            world frame; the pose must put the tip there.
        seed: Seed of the Sobol sequences; the result is deterministic for a seed and effort.
        effort: How much work to do (unitless): ``32768 * effort`` global samples and
            ``32 * effort`` local runs (at least 4; times ``7 / n`` for more than 7 joints, see
            :func:`work_plan`). The plan depends on the effort and ``n`` only, not on a clock,
            so results are reproducible; on a quiet 2-core machine a 7-joint arm
            takes well under ``effort`` seconds (scripts/bench/bench_optimize.py measures it); the
            result
            reports the seconds taken.
        max_subsets: Cap on ``C(n, failures)``.
        constraints: What the pose must satisfy (:class:`ftarm.cell.constraints.Constraints`);
            ``None``: the defaults (10 mm clear of itself and of the default cell, 5 % of each
            range inside the limits); :data:`ftarm.cell.constraints.UNCONSTRAINED` for none.
        progress: Called as ``progress(stage, done, total)``.

    Returns:
        The :class:`PoseResult`.

    When the objective is 0 at every pose (a structurally intolerant joint, see
    :mod:`ftarm.arm.structure`; no redundancy for ``failures``; an arm that never spans the task),
    no search is run: the result has value 0, status :data:`NO_SEARCH` and a message saying
    why, at the arm's default pose (``ready``, else ``middle``, or a clear pose when that one
    is not; with a target, the first inverse-kinematics solution).

    Raises:
        NoFeasiblePoseError: when no sampled pose is clear (or reaches the target clear).
    """
    chosen, target_arr = check_search(
        arm,
        objective=objective,
        failures=failures,
        effort=effort,
        target=target,
        max_subsets=max_subsets,
    )
    started = time.perf_counter()
    active = resolve(arm, constraints)
    problem = SearchProblem(arm, chosen, failures, target_arr, max_subsets, active)
    structure = structural_check(arm, method="direct")  # an early answer needs no kernels
    hopeless = _hopeless(arm, structure, failures) if chosen.whole_task else None
    samples, starts = work_plan(effort, arm.n)
    points = SobolPoints(arm.n, seed)
    span = arm.kin.upper - arm.kin.lower
    lower, upper = problem.lower, problem.upper
    if hopeless is not None and target_arr is None:
        q0 = _idle_pose(problem, seed)
        return _no_search(problem, q0, hopeless, structure, started, effort, seed)
    fallback = _first_clear(problem, seed) if target_arr is None else None

    if target_arr is None:
        pool = max(64, (32 if active.clearance is None else POOL_PER_START) * starts)
        best_Q, best_v = _global_stage(problem, points, samples, pool, progress)
        seeds = _distinct_best(best_Q, best_v, starts, span, active)
        if not seeds:
            assert fallback is not None
            seeds = [fallback]
    else:
        found, tries = _target_seeds(problem, points, starts, progress)
        if hopeless is not None:
            return _no_search(problem, found[0], hopeless, structure, started, effort, seed, tries)
        Qf = np.array(found)
        vals = np.array([float(np.min(problem.values(q))) for q in Qf])
        seeds = _distinct_best(Qf, vals, starts, span, None)
        samples = tries

    (q, value, res), reached = _local_runs(problem, seeds, progress)
    vals_q = problem.values(q)
    value = float(np.min(vals_q))
    violation = [
        0.0,
        float(np.max(np.maximum(lower - q, 0)) + np.max(np.maximum(q - upper, 0))),
    ]
    if problem.clearance is not None:
        violation.append(float(max(0.0, -np.min(problem.clearance.evaluate(q)[0]))))
    tip_error = _tip_error(problem, q)
    if target_arr is not None:
        violation.append(float(np.max(np.abs(problem.tip_residual(q)))))
    optimality, active_subsets = _optimality(problem, q, value)
    seconds = time.perf_counter() - started

    # Confirm on a fresh arm (its own Pinocchio data) with one SVD per locked subset, and
    # re-check the clearance on the exact meshes.
    J = Arm(arm.kin, arm.task).jacobian(q)
    ft = fault_tolerance(J, failures, max_subsets=max_subsets, method="compiled")
    confirmed_values = chosen.confirm_at(q, J, ft)
    confirmed = float(np.min(confirmed_values))
    return PoseResult(
        info=arm.info(),
        unit=chosen.unit,
        objective=chosen.name,
        q=q,
        value=value,
        measures=ft,
        seconds=seconds,
        effort=float(effort),
        seed=seed,
        convergence=Convergence(
            status=int(res.status),
            message=str(res.message),
            iterations=int(res.nit),
            constraint_residual=max(violation),
            optimality_residual=optimality,
            active=tuple(_active_subsets(ft, active_subsets)),
            local_runs=len(seeds),
            samples=samples,
        ),
        confirmed_value=confirmed,
        target=None if target_arr is None else tuple(float(v) for v in target_arr),
        tip_error=tip_error,
        start_values=tuple(sorted(reached, reverse=True)),
        cell=active.report(arm, q),
        structure=structure,
        critical=_critical(ft, confirmed_values),
    )


def _critical(ft: FaultTolerance, values: NDArray[np.float64]) -> tuple[int, ...]:
    """The joints of the subset whose value is the smallest of ``values`` (one per subset)."""
    return tuple(int(j) for j in ft.subsets[int(np.argmin(values))])


def _target_seeds(
    problem: SearchProblem, points: SobolPoints, starts: int, progress: ProgressCallback | None
) -> tuple[list[NDArray[np.float64]], int]:
    """Inverse-kinematics seeds that put the tip at the target, and the starts tried.

    Raises:
        NoFeasiblePoseError: when none does (and is clear, with a clearance).
    """
    arm, active, target = problem.arm, problem.active, problem.target
    assert target is not None
    tries = max(4 * starts, 32)
    found = _ik_seeds(problem, points.draw(tries, problem.lower, problem.upper))
    if not found:
        clear = "" if active.clearance is None else " and is clear of the arm and its cell"
        raise NoFeasiblePoseError(
            f"no pose of {arm.name} within its joint limits puts the tip at the target "
            f"{target.tolist()}{clear} (tried {tries} inverse-kinematics starts); check "
            "that it is within reach and in the world frame [m, rad]",
            tried=tries,
            clearance=active.options.clearance if active.clearance is not None else 0.0,
        )
    if progress is not None:
        progress("global", tries, tries)
    return found, tries


def _local_runs(
    problem: SearchProblem, seeds: list[NDArray[np.float64]], progress: ProgressCallback | None
) -> tuple[tuple[NDArray[np.float64], float, Any], list[float]]:
    """The local search from every seed: the best ``(q, value, scipy result)`` and every
    value reached."""
    best: tuple[NDArray[np.float64], float, Any] | None = None
    reached = []
    with serial():  # one pose at a time: thread pools cost more than they give
        for i, q0 in enumerate(seeds):
            q, value, res = local_search(problem, q0)
            reached.append(value)
            if best is None or value > best[1]:
                best = (q, value, res)
            if progress is not None:
                progress("local", i + 1, len(seeds))
    assert best is not None
    return best, reached


def _tip_error(problem: SearchProblem, q: NDArray[np.float64]) -> tuple[float, ...] | None:
    """Distance [m] (and, for a held orientation, angle [rad]) from the tip to the target."""
    if problem.target is None:
        return None
    R, p = problem.arm.tip_pose(q)
    out: tuple[float, ...] = (float(np.linalg.norm(p - problem.target[:3])),)
    if problem.target_rotation is not None:
        out += (float(np.linalg.norm(pin.log3(problem.target_rotation.T @ R))),)
    return out


def _idle_pose(problem: SearchProblem, seed: int) -> NDArray[np.float64]:
    """The pose a search that is not run returns: the default pose when it is usable, else
    the first clear sampled pose."""
    q0 = _default_pose(problem.arm)
    inside = bool(np.all((q0 >= problem.lower) & (q0 <= problem.upper)))
    return q0 if inside and problem.active.passes(q0) else _first_clear(problem, seed)


def search_needed(arm: Arm, objective: str | Objective = "worst-case", failures: int = 1) -> bool:
    """Whether :func:`optimize_pose` without a target will search (and so use the compiled
    kernels): not when the objective is 0 at every pose (a structurally intolerant joint, no
    redundancy, an arm that never spans the task), found by the same direct structural test.
    """
    chosen = get_objective(objective, failures, arm)
    if not chosen.whole_task:
        return True
    return _hopeless(arm, structural_check(arm, method="direct"), failures) is None


def _hopeless(arm: Arm, structure: Structure, failures: int) -> str | None:
    """Why the objective is 0 at every pose (so no search can help), or ``None``."""
    if structure.intolerant:
        return f"structurally intolerant: {structure.explanation}"
    if ideal_worst_case(arm.m, arm.n, failures) == 0:
        return (
            f"not redundant: locking {failures} of n = {arm.n} joints leaves at most "
            f"{arm.n - failures} for an m = {arm.m} task, so any such failure leaves it singular"
        )
    return structure.explanation  # the healthy arm never spans the task, or None


def _default_pose(arm: Arm) -> NDArray[np.float64]:
    return arm.pose("ready" if "ready" in arm.poses else "middle")


def _no_search(
    problem: SearchProblem,
    q: NDArray[np.float64],
    why: str,
    structure: Structure,
    started: float,
    effort: float,
    seed: int,
    samples: int = 0,
) -> PoseResult:
    """The result when the objective is 0 at every pose: no search, value exactly 0."""
    arm = problem.arm
    J = Arm(arm.kin, arm.task).jacobian(q)
    ft = fault_tolerance(J, problem.failures, max_subsets=problem.max_subsets, method="direct")
    confirmed = float(np.min(problem.objective.confirm_at(q, J, ft)))
    tip_error = _tip_error(problem, q)
    residual = 0.0
    if problem.target is not None:
        residual = float(np.max(np.abs(problem.tip_residual(q))))
    zero = np.flatnonzero(np.asarray(problem.objective.values_at(q, J, ft)) <= 1e-6)
    return PoseResult(
        info=arm.info(),
        unit=problem.objective.unit,
        objective=problem.objective.name,
        q=q,
        value=0.0,
        measures=ft,
        seconds=time.perf_counter() - started,
        effort=float(effort),
        seed=seed,
        convergence=Convergence(
            status=NO_SEARCH,
            message=f"no search: {why}",
            iterations=0,
            constraint_residual=residual,
            optimality_residual=0.0,
            active=tuple(_active_subsets(ft, tuple(int(a) for a in zero))),
            local_runs=0,
            samples=samples + structure.samples,
        ),
        confirmed_value=confirmed,
        target=None if problem.target is None else tuple(float(v) for v in problem.target),
        tip_error=tip_error,
        start_values=(),
        cell=problem.active.report(arm, q),
        structure=structure,
    )


def _first_clear(problem: SearchProblem, seed: int) -> NDArray[np.float64]:
    """A clear pose, found before the search starts (a seed when no pool pose is clear).

    Raises:
        NoFeasiblePoseError: when none of :data:`FEASIBILITY_TRIES` Sobol poses is clear.
    """
    active = problem.active
    points = SobolPoints(problem.arm.n, seed + 1)
    chunk = 64
    for _ in range(0, FEASIBILITY_TRIES, chunk):
        for q in points.draw(chunk, problem.lower, problem.upper):
            if active.passes(q):
                return q
    clearance = active.options.clearance
    floor = active.model is not None and active.model.cell is DEFAULT_FLOOR
    raise NoFeasiblePoseError(
        f"no sampled pose of {problem.arm.name} is {clearance:g} m clear of itself and its cell "
        f"(tested {FEASIBILITY_TRIES} poses within the limit margins); check the cell's "
        "obstacles against the arm's base, or lower the clearance"
        + (
            "; the default floor through the base (z = 0) may cut the arm's first links: set `cell`"
            if floor
            else ""
        ),
        tried=FEASIBILITY_TRIES,
        clearance=clearance,
        parameter="cell" if floor else None,
    )


def _active_subsets(ft: FaultTolerance, active: tuple[int, ...]) -> list[tuple[int, ...]]:
    """The joint subsets of active constraint indices."""
    return [ft.subsets[a] for a in active]
