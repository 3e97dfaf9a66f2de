r"""The best nominal pose: maximise the dexterity left after the worst joint failure.

The objective is a max-min, :math:`\max_q \min_f g_f(q)`. It is not smooth where the
critical joint changes, and that is where optima sit, so a gradient method on ``min`` stalls.
ftarm searches in two stages:

1. **Global**: scrambled Sobol poses within the joint limits, measured in batches.
2. **Local**: from the best distinct seeds, SLSQP on the epigraph form
   :math:`\max_{q,t} t` subject to :math:`g_f(q) \ge t` for every f, within the joint limits,
   with analytic gradients of the singular values (:mod:`ftarm.gradients`,
   :mod:`ftarm.kinematics`).

With a target, the tip must reach a position (or pose). The seeds then come from damped
least-squares inverse kinematics started from Sobol poses, and the equality constraints join
the local stage.

The work plan (how many samples and seeds) follows from the budget alone, not from a clock,
so a run is deterministic for a given seed and budget. The value is confirmed at the end by
recomputing it from scratch, with a fresh arm and one SVD per locked joint.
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

from ftarm.arm import Arm, SobolPoints
from ftarm.defaults import DEFAULT_BUDGET, MAX_BUDGET
from ftarm.exceptions import InvalidInputError, SizeLimitError
from ftarm.measures import (
    DEFAULT_MAX_SUBSETS,
    FaultTolerance,
    fault_tolerance,
)
from ftarm.objectives import Objective, get_objective

#: Global samples and local seeds per second of budget.
SAMPLES_PER_SECOND = 32768
STARTS_PER_SECOND = 32

#: Maximum SLSQP iterations per local run.
LOCAL_MAXITER = 200

ProgressCallback = Callable[[str, int, int], None]


@dataclass(frozen=True)
class Convergence:
    """How the local search converged.

    Attributes:
        status: SLSQP's exit mode (0 = converged).
        message: SLSQP's message.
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
        value: The objective at ``q`` (unitless).
        measures: The fault-tolerance measures at ``q``.
        seconds: Wall-clock time of the search [s].
        budget: The nominal budget [s].
        seed: The seed.
        convergence: The local search's report.
        confirmed_value: The objective recomputed from scratch (fresh arm, one SVD per subset).
        target: The tip target (position [m], optionally roll-pitch-yaw [rad]) or ``None``.
        tip_error: Distance from the target position [m] and, with an orientation, the
            rotation angle to it [rad]; ``None`` without a target.
        start_values: The value reached from each local seed, best first.
    """

    info: dict[str, Any]
    objective: str
    q: NDArray[np.float64]
    value: float
    measures: FaultTolerance
    seconds: float
    budget: float
    seed: int
    convergence: Convergence
    confirmed_value: float
    target: tuple[float, ...] | None
    tip_error: tuple[float, ...] | None
    start_values: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON form: identity keys, ``q``, ``objective``, ``value``, ``seconds``, the
        convergence report, the confirmation and the measures' keys."""
        c = self.convergence
        out: dict[str, Any] = {
            **self.info,
            "q": self.q.tolist(),
            "objective": self.objective,
            "value": self.value,
            "seconds": self.seconds,
            "budget": self.budget,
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
            "confirmation_error": abs(self.confirmed_value - self.value),
            "target": None if self.target is None else list(self.target),
            "tip_error": None if self.tip_error is None else list(self.tip_error),
            "start_values": list(self.start_values),
        }
        out.update(self.measures.to_dict())
        return out


class _Problem:
    """The epigraph problem for one arm, objective and (optional) target."""

    def __init__(
        self,
        arm: Arm,
        objective: Objective,
        failures: int,
        target: NDArray[np.float64] | None,
        max_subsets: int,
    ) -> None:
        self.arm = arm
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
        vals, grad = self.objective.values_and_gradients(J, dJ, ft)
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
            "--target must be x,y,z [m] or x,y,z,roll,pitch,yaw [m, rad], finite numbers"
        )
    return t


def _ik_seeds(
    problem: _Problem, starts: NDArray[np.float64], iterations: int = 60
) -> list[NDArray[np.float64]]:
    """Damped least-squares IK from each start; keep those that reach the target."""
    arm = problem.arm
    out = []
    for q0 in starts:
        q = q0.copy()
        for _ in range(iterations):
            r = problem.tip_residual(q)
            if np.linalg.norm(r) < 1e-10:
                break
            A = problem.tip_residual_jacobian(q)
            step = A.T @ np.linalg.solve(A @ A.T + 1e-4 * np.eye(len(r)), r)
            q = np.clip(q - step, arm.kin.lower, arm.kin.upper)
        if np.linalg.norm(problem.tip_residual(q)) < 1e-6:
            out.append(q)
    return out


def _distinct_best(
    Q: NDArray[np.float64], values: NDArray[np.float64], count: int, span: NDArray[np.float64]
) -> list[NDArray[np.float64]]:
    """The ``count`` best poses, skipping any within 5 % of the range of a better one."""
    chosen: list[NDArray[np.float64]] = []
    for i in np.argsort(-values, kind="stable"):
        q = Q[i]
        if all(np.max(np.abs(q - c) / span) > 0.05 for c in chosen):
            chosen.append(q)
            if len(chosen) == count:
                break
    return chosen


def _local(problem: _Problem, q0: NDArray[np.float64]) -> tuple[NDArray[np.float64], float, Any]:
    """SLSQP on the epigraph form from ``q0``; returns ``(q, value, scipy result)``."""
    from scipy.optimize import minimize

    arm = problem.arm
    n = arm.n
    t0 = float(np.min(problem.values(q0)))
    x0 = np.concatenate((q0, [t0]))
    bounds = [(lo, hi) for lo, hi in zip(arm.kin.lower, arm.kin.upper, strict=True)]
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
    q = np.clip(res.x[:n], arm.kin.lower, arm.kin.upper)
    if problem.target is not None and np.linalg.norm(problem.tip_residual(q)) > 1e-6:
        return q0, t0, res
    value = float(np.min(problem.values(q)))
    if value < t0:  # never return worse than the seed
        return q0, t0, res
    return q, value, res


def _optimality(
    problem: _Problem, q: NDArray[np.float64], value: float
) -> tuple[float, tuple[int, ...]]:
    """KKT residual of the max-min at q (see :class:`Convergence`) and the active subsets."""
    from scipy.optimize import nnls

    vals, grad = problem._eval(q)
    tol = 1e-6 * max(1.0, abs(value))
    active = np.flatnonzero(vals <= value + tol)
    G = grad[active]  # (a, n)
    arm = problem.arm
    span = arm.kin.upper - arm.kin.lower
    at_bound = (q <= arm.kin.lower + 1e-7 * span) | (q >= arm.kin.upper - 1e-7 * span)
    keep = ~at_bound
    G = G[:, keep]
    if problem.target is not None and G.shape[1]:
        A = problem.tip_residual_jacobian(q)[:, keep]
        # Remove the components the target constraints can absorb.
        basis, _, _ = np.linalg.svd(A.T, full_matrices=False)
        G = G - (G @ basis) @ basis.T
    if G.shape[1] == 0:
        return 0.0, tuple(int(a) for a in active)
    w = 1e3 * max(1.0, float(np.max(np.abs(G))))
    M = np.vstack((G.T, w * np.ones((1, len(active)))))
    rhs = np.concatenate((np.zeros(G.shape[1]), [w]))
    lam, _ = nnls(M, rhs)
    lam = lam / max(lam.sum(), 1e-300)
    return float(np.linalg.norm(G.T @ lam)), tuple(int(a) for a in active)


def optimize_pose(
    arm: Arm,
    *,
    objective: str | Objective = "worst-case",
    failures: int = 1,
    target: ArrayLike | None = None,
    seed: int = 0,
    budget: float = DEFAULT_BUDGET,
    max_subsets: int = DEFAULT_MAX_SUBSETS,
    progress: ProgressCallback | None = None,
) -> PoseResult:
    """Search the configuration that maximises the worst-case locked dexterity.

    Args:
        arm: The arm and its task space.
        objective: An :class:`ftarm.objectives.Objective`, or its name: ``"worst-case"``
            (min over failures of the locked dexterity), ``"index"`` (the same divided by
            sigma_1, scale-free) or ``"relative-manipulability"`` (min over joints of
            sqrt(N_f)).
        failures: Joints locked at once.
        target: Tip target: ``x, y, z`` [m] or ``x, y, z, roll, pitch, yaw`` [m, rad] in the
            world frame; the pose must put the tip there.
        seed: Seed of the Sobol sequences; the result is deterministic for a seed and budget.
        budget: Nominal work budget [s]: ``32768 * budget`` global samples and
            ``32 * budget`` local runs (at least 4). The plan depends on the budget only, not
            on a clock, so results are reproducible; on a quiet 2-core machine a 7-joint arm
            takes well under the budget (scripts/bench_optimize.py measures it).
        max_subsets: Cap on ``C(n, failures)``.
        progress: Called as ``progress(stage, done, total)``.

    Returns:
        The :class:`PoseResult`.
    """
    chosen = get_objective(objective, failures)
    if not (isinstance(budget, (int, float)) and math.isfinite(budget) and budget > 0):
        raise InvalidInputError(f"--budget must be a positive number of seconds, got {budget!r}")
    if budget > MAX_BUDGET:
        raise SizeLimitError(
            f"a budget of {budget:g} s is over the largest ftarm plans for ({MAX_BUDGET:g} s, a "
            "day of work); run several searches with different seeds instead",
            parameter="budget",
            value=float(budget),
            limit=MAX_BUDGET,
        )
    target_arr = _parse_target(arm, target)
    started = time.perf_counter()
    problem = _Problem(arm, chosen, failures, target_arr, max_subsets)
    samples = int(max(256, SAMPLES_PER_SECOND * budget))
    starts = int(max(4, round(STARTS_PER_SECOND * budget)))
    points = SobolPoints(arm.n, seed)
    span = arm.kin.upper - arm.kin.lower

    if target_arr is None:
        # Stream the samples in chunks and keep a bounded pool of the best ones, so memory
        # does not grow with the budget.
        pool = max(64, 32 * starts)
        best_Q = np.empty((0, arm.n))
        best_v = np.empty(0)
        chunk = 4096
        for i in range(0, samples, chunk):
            Q = points.draw(min(chunk, samples - i), arm.kin.lower, arm.kin.upper)
            ft = fault_tolerance(
                arm.jacobians(Q, method="compiled"),
                failures,
                max_subsets=max_subsets,
                method="compiled",
            )
            v = np.min(chosen.values(ft), axis=-1)
            best_Q = np.concatenate((best_Q, Q))
            best_v = np.concatenate((best_v, v))
            if len(best_v) > pool:
                keep = np.argsort(-best_v, kind="stable")[:pool]
                best_Q, best_v = best_Q[keep], best_v[keep]
            if progress is not None:
                progress("global", min(i + chunk, samples), samples)
        seeds = _distinct_best(best_Q, best_v, starts, span)
    else:
        tries = max(4 * starts, 32)
        Q = points.draw(tries, arm.kin.lower, arm.kin.upper)
        found = _ik_seeds(problem, Q)
        if not found:
            raise InvalidInputError(
                f"no pose of {arm.name} within its joint limits puts the tip at the target "
                f"{target_arr.tolist()} (tried {tries} inverse-kinematics starts); check that it "
                "is within reach and in the world frame [m, rad]"
            )
        if progress is not None:
            progress("global", tries, tries)
        Qf = np.array(found)
        vals = np.array([float(np.min(problem.values(q))) for q in Qf])
        seeds = _distinct_best(Qf, vals, starts, span)
        samples = tries

    best: tuple[NDArray[np.float64], float, Any] | None = None
    reached = []
    for i, q0 in enumerate(seeds):
        q, value, res = _local(problem, q0)
        reached.append(value)
        if best is None or value > best[1]:
            best = (q, value, res)
        if progress is not None:
            progress("local", i + 1, len(seeds))
    assert best is not None
    q, value, res = best
    vals_q = problem.values(q)
    value = float(np.min(vals_q))
    violation = [
        0.0,
        float(np.max(np.maximum(arm.kin.lower - q, 0)) + np.max(np.maximum(q - arm.kin.upper, 0))),
    ]
    tip_error: tuple[float, ...] | None = None
    if target_arr is not None:
        r = problem.tip_residual(q)
        violation.append(float(np.max(np.abs(r))))
        R, p = arm.tip_pose(q)
        tip_error = (float(np.linalg.norm(p - target_arr[:3])),)
        if problem.target_rotation is not None:
            tip_error += (float(np.linalg.norm(pin.log3(problem.target_rotation.T @ R))),)
    optimality, active = _optimality(problem, q, value)
    seconds = time.perf_counter() - started

    # Confirm on a fresh arm (its own Pinocchio data) with one SVD per locked subset.
    J = Arm(arm.kin, arm.task).jacobian(q)
    ft = fault_tolerance(J, failures, max_subsets=max_subsets, method="compiled")
    confirmed = float(np.min(chosen.confirm(J, ft)))
    return PoseResult(
        info=arm.info(),
        objective=chosen.name,
        q=q,
        value=value,
        measures=ft,
        seconds=seconds,
        budget=float(budget),
        seed=seed,
        convergence=Convergence(
            status=int(res.status),
            message=str(res.message),
            iterations=int(res.nit),
            constraint_residual=max(violation),
            optimality_residual=optimality,
            active=tuple(_active_subsets(ft, active)),
            local_runs=len(seeds),
            samples=samples,
        ),
        confirmed_value=confirmed,
        target=None if target_arr is None else tuple(float(v) for v in target_arr),
        tip_error=tip_error,
        start_values=tuple(sorted(reached, reverse=True)),
    )


def _active_subsets(ft: FaultTolerance, active: tuple[int, ...]) -> list[tuple[int, ...]]:
    """The joint subsets of active constraint indices."""
    return [ft.subsets[a] for a in active]
