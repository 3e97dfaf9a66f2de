"""Artificial joint limits that maximise the failure-tolerant workspace or the probability of
finishing the task (docs/theory.md §10).

The search is derivative-free on the exact planar evaluator
(:mod:`ftarm.failure.tolerant_workspace`): each free joint's range is a centre and a half-width,
clipped to the joint's limits; random boxes are scored and a coordinate search with shrinking
steps improves the best few (measured against Nelder-Mead and random boxes alone by
``scripts/bench/bench_limits.py``: the largest areas, for the fewest boxes). The score is
counted on a grid of targets, so it is piecewise constant; the search scores boxes on an even
subset of at most ``search_targets`` targets, and the result is scored again on every target.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ftarm.exceptions import InvalidInputError, LockRangeError
from ftarm.failure.completion import completion_probability
from ftarm.failure.tolerant_workspace import PlanarChain, ToleranceMap

Objective = Literal["area", "probability"]

#: The searches :func:`design_limits` can run (``scripts/bench/bench_limits.py`` compares them).
Method = Literal["hybrid", "nelder-mead", "coordinate", "random"]

#: The method names, for validation and listings.
METHODS = ("hybrid", "nelder-mead", "coordinate", "random")

#: Smallest half-width [rad] of a searched range.
MIN_HALF_WIDTH = 1e-3


@dataclass(frozen=True)
class LimitsDesign:
    """Artificial limits and what they give.

    Attributes:
        joints: The joints' names.
        lower, upper: The artificial range of each joint [rad].
        tolerant: Targets in FTW(C_A).
        healthy: Targets reachable inside the box.
        targets: Targets scored.
        cell: Area [m²] each target stands for (0 for a list of targets).
        probability: Mean ``P(complete | t)`` over the targets.
        probabilities: ``(N,)``: ``P(complete | t)`` per target.
        verdicts: Healthy, shares and tolerant verdicts per target.
        objective: ``"area"`` or ``"probability"``.
        evaluations: Scores computed by the search.
        seconds: Wall time of the search [s].
    """

    joints: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    tolerant: int
    healthy: int
    targets: int
    cell: float
    probability: float
    probabilities: NDArray[np.float64]
    verdicts: ToleranceMap
    objective: str
    evaluations: int
    seconds: float

    @property
    def area(self) -> float:
        """FTW(C_A)'s area [m²]: tolerant targets times the cell."""
        return self.tolerant * self.cell

    @property
    def healthy_area(self) -> float:
        """The area [m²] reachable inside the box."""
        return self.healthy * self.cell

    @property
    def tolerant_share(self) -> float:
        """Tolerant targets over healthy ones (0 when none is healthy)."""
        return self.tolerant / self.healthy if self.healthy else 0.0


def check_fixed(
    chain: PlanarChain, fixed: Mapping[str, tuple[float, float]]
) -> dict[int, tuple[float, float]]:
    """Fixed ranges by joint index.

    Raises:
        InvalidInputError: for an unknown joint.
        LockRangeError: for a range with LO > HI or outside the joint's limits.
    """
    out: dict[int, tuple[float, float]] = {}
    for name, (lo, hi) in fixed.items():
        if name not in chain.names:
            raise InvalidInputError(
                f"`fix` names {name!r}, not a joint of the arm; valid: {', '.join(chain.names)}",
                parameter="fix",
            )
        k = chain.names.index(name)
        limits = (chain.lower[k], chain.upper[k])
        problem = None
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            problem = "is not a range"
        elif lo < limits[0] - 1e-9 or hi > limits[1] + 1e-9:
            problem = "leaves its limits"
        if problem is not None:
            raise LockRangeError(name, lo, hi, *limits, problem)
        out[k] = (max(lo, limits[0]), min(hi, limits[1]))
    return out


class _Score:
    """The objective of a box on a set of targets, counting its evaluations."""

    def __init__(
        self,
        chain: PlanarChain,
        targets: NDArray[np.float64],
        objective: Objective,
        probabilities: Sequence[float],
    ) -> None:
        self.chain, self.targets, self.objective = chain, targets, objective
        self.probabilities = tuple(probabilities)
        self.calls = 0

    def __call__(self, lower: NDArray[np.float64], upper: NDArray[np.float64]) -> float:
        self.calls += 1
        if self.objective == "area":
            return float(np.mean(self.chain.tolerant(self.targets, lower, upper)))
        result = self.chain.evaluate(self.targets, lower, upper)
        return float(
            np.mean(completion_probability(result.healthy, result.shares, self.probabilities))
        )


class _Box:
    """Box bounds from search variables: a centre and a half-width per free joint."""

    def __init__(self, chain: PlanarChain, fixed: Mapping[int, tuple[float, float]]) -> None:
        self.lo = np.array(chain.lower)
        self.hi = np.array(chain.upper)
        self.fixed = dict(fixed)
        self.free = [k for k in range(3) if k not in self.fixed]

    def bounds(self, x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        lower, upper = self.lo.copy(), self.hi.copy()
        for k, (lo, hi) in self.fixed.items():
            lower[k], upper[k] = lo, hi
        for j, k in enumerate(self.free):
            centre = float(np.clip(x[2 * j], self.lo[k], self.hi[k]))
            half = max(abs(float(x[2 * j + 1])), MIN_HALF_WIDTH)
            lower[k] = max(self.lo[k], centre - half)
            upper[k] = min(self.hi[k], centre + half)
        return lower, upper

    def random(self, rng: np.random.Generator) -> NDArray[np.float64]:
        x = []
        for k in self.free:
            span = self.hi[k] - self.lo[k]
            x += [rng.uniform(self.lo[k], self.hi[k]), rng.uniform(0.05, 0.5) * span]
        return np.array(x)


def _coordinate_search(
    score: _Score, box: _Box, x: NDArray[np.float64], value: float, step: float
) -> tuple[NDArray[np.float64], float]:
    """Move one variable at a time by ±step while it helps; halve the step down to 1e-3 rad."""
    while step >= 1e-3:
        improved = False
        for i in range(len(x)):
            for sign in (1.0, -1.0):
                trial = x.copy()
                trial[i] += sign * step
                v = score(*box.bounds(trial))
                if v > value:
                    x, value, improved = trial, v, True
                    break
        if not improved:
            step /= 2
    return x, value


def _search(
    score: _Score, box: _Box, rng: np.random.Generator, samples: int, polish: int, method: str
) -> NDArray[np.float64]:
    """The best search variables found by ``method`` (see :func:`design_limits`)."""
    from scipy.optimize import minimize

    if not box.free:
        return np.zeros(0)
    candidates = [box.random(rng) for _ in range(samples)]
    values = [score(*box.bounds(x)) for x in candidates]
    order = np.argsort(values)[::-1][:polish]
    if method == "random":
        return candidates[int(order[0])]
    best: list[tuple[float, NDArray[np.float64]]] = []
    for i in order:
        x, value = candidates[i], values[i]
        if method in ("hybrid", "nelder-mead"):
            res = minimize(
                lambda v: -score(*box.bounds(v)),
                x,
                method="Nelder-Mead",
                options={"maxfev": 300, "xatol": 1e-3, "fatol": 1e-9, "adaptive": True},
            )
            x, value = np.asarray(res.x), -float(res.fun)
        if method == "coordinate":
            x, value = _coordinate_search(score, box, x, value, 0.2)
        best.append((value, x))
    value, x = max(best, key=lambda item: item[0])
    if method == "hybrid":
        x, value = _coordinate_search(score, box, np.asarray(x), value, 0.05)
    return np.asarray(x)


def design_limits(
    chain: PlanarChain,
    targets: NDArray[np.float64],
    *,
    cell: float = 0.0,
    objective: Objective = "area",
    probabilities: Sequence[float] = (0.0, 0.0, 0.0),
    fixed: Mapping[str, tuple[float, float]] | None = None,
    samples: int = 400,
    polish: int = 6,
    search_targets: int = 6000,
    seed: int = 0,
    method: Method = "coordinate",
) -> LimitsDesign:
    """Artificial limits of a planar 3R arm that maximise ``objective`` over ``targets``.

    Args:
        chain: The arm.
        targets: ``(N, 2)`` targets [m].
        cell: Area [m²] each target stands for (a grid's square; 0 for a list).
        objective: ``"area"``: the number of targets in FTW(C_A); ``"probability"``: the mean
            ``P(complete | t)``.
        probabilities: Each joint's failure probability (the ``probability`` objective and the
            reported probabilities).
        fixed: Ranges [rad] that are not searched, by joint name.
        samples: Random boxes scored before the polish.
        polish: The best random boxes improved by the search.
        search_targets: The most targets the search scores a box on (an even subsample).
        seed: Seed of the random boxes.
        method: ``"coordinate"``: a coordinate search (steps from 0.2 rad, halved down to
            1e-3 rad) from each of the best ``polish`` random boxes; ``"hybrid"``: Nelder-Mead
            from each, then a coordinate search from the best; ``"nelder-mead"`` without that
            finish; ``"random"``: the best random box.

    Returns:
        The :class:`LimitsDesign`, scored on every target.

    Raises:
        InvalidInputError, LockRangeError: for bad ``fixed`` ranges, no targets or bad counts.
    """
    targets = np.atleast_2d(np.asarray(targets, dtype=float))
    if targets.size == 0:
        raise InvalidInputError("there are no targets to design the limits for", parameter="region")
    if objective not in ("area", "probability"):
        raise InvalidInputError(f"`objective` must be area or probability, got {objective!r}")
    if method not in METHODS:
        raise InvalidInputError(f"`method` must be one of {', '.join(METHODS)}, got {method!r}")
    box = _Box(chain, check_fixed(chain, fixed or {}))
    start = time.perf_counter()
    stride = max(1, math.ceil(len(targets) / search_targets))
    score = _Score(chain, targets[::stride], objective, probabilities)
    x = _search(score, box, np.random.default_rng(seed), samples, polish, method)
    lower, upper = box.bounds(x)
    result = chain.evaluate(targets, lower, upper)
    probability = completion_probability(result.healthy, result.shares, probabilities)
    return LimitsDesign(
        joints=chain.names,
        lower=tuple(float(v) for v in lower),
        upper=tuple(float(v) for v in upper),
        tolerant=int(result.tolerant.sum()),
        healthy=int(result.healthy.sum()),
        targets=len(targets),
        cell=float(cell),
        probability=float(np.mean(probability)),
        probabilities=probability,
        verdicts=result,
        objective=objective,
        evaluations=score.calls,
        seconds=time.perf_counter() - start,
    )
