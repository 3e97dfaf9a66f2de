"""Artificial joint limits for a spatial arm, designed with batched reach sweeps
(docs/theory.md §10).

After joint j locks, the other joints use their full range, so the lock angles that strand a
target are the same whatever the box C_A: a target is in FTW(C_A) when the healthy arm reaches
it inside C_A and no joint's artificial range meets an interval of lock angles that strands it.
The design uses that split:

1. A *survey*: one reach sweep over the joints' whole ranges (at the search's effort) gives
   every target's stranding intervals per joint and a pool of witness poses.
2. A *coordinate search* over the box's bounds (each bound moved by shrinking steps, a move kept
   when it raises the score, or widens the box at the same score). With the ``area`` objective
   a box's score counts the targets whose intervals miss it and that the healthy arm reaches
   inside it, known from a pooled witness inside the box or else from batched inverse
   kinematics within the box (:func:`ftarm.failure.reach.healthy_reach`, whose witnesses join
   the pool). With the ``probability`` objective it is the mean ``P(complete | t)`` over the
   targets (:func:`ftarm.failure.completion.completion_probability`), each joint's share the
   part of its range that the union of the target's intervals leaves free
   (:meth:`Strandings.shares`), 0 for a target the healthy arm does not reach inside the box.
3. *Confirmation rounds*: a reach sweep with the box's ranges and the healthy arm inside them
   (:func:`ftarm.failure.reach.reach_targets` with ``healthy_in_ranges``) finds intervals the
   survey's coarser grid missed; they join the survey and the search runs again. The box with
   the most tolerant targets (the highest mean P(complete)) in a confirmation is kept.
4. The *verdict*: a reach sweep with the kept box at the full effort. Its tolerant targets are
   the ones reported: exactly what ``ftarm reach --lock-range J=LO:HI ...
   --healthy-in-lock-ranges`` says with those ranges and that effort, and so are its
   P(complete) per target (:func:`ftarm.failure.completion.reach_completion`).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.arm import Arm
from ftarm.cell.constraints import ActiveConstraints, Constraints, resolve
from ftarm.exceptions import InvalidInputError, allocating
from ftarm.failure.completion import completion_probability, reach_completion
from ftarm.failure.reach import (
    LockRange,
    ReachResult,
    ReachSettings,
    healthy_reach,
    lock_ranges,
    reach_targets,
)
from ftarm.workmap.grid import Grid

#: Steps [rad or m] of the coordinate search, largest first.
STEPS = (0.4, 0.2, 0.1, 0.05)

#: Smallest width of a searched range [rad or m].
MIN_WIDTH = 0.05

Objective = Literal["area", "probability"]


@dataclass(frozen=True)
class SpatialDesign:
    """Artificial limits of a spatial arm and the reach sweep that judged them.

    Attributes:
        joints: The joints' names.
        lower, upper: Each joint's artificial range [rad or m].
        result: The verdict: the reach sweep with these ranges at the full effort, the healthy
            arm inside them.
        search: The effort of the survey, the search and the confirmations.
        evaluations: Boxes scored by the coordinate search.
        confirmed: The objective in each confirmation sweep (search effort), in order: its
            tolerant targets (``area``) or its mean P(complete) (``probability``).
        predicted: The search's score for the kept box before its confirmation (a count of
            targets, or a mean P(complete)).
        seconds: Wall time [s].
        objective: ``"area"`` or ``"probability"``.
        probabilities: Each joint's failure probability the ``probability`` objective used
            (``None`` for ``area``).
    """

    joints: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    result: ReachResult = field(repr=False)
    search: ReachSettings
    evaluations: int
    confirmed: tuple[float, ...]
    predicted: float
    seconds: float
    objective: Objective = "area"
    probabilities: tuple[float, ...] | None = None

    def search_effort(self) -> dict[str, int]:
        """The search's effort: ``starts``, ``angles``, ``bisections``."""
        cfg = self.search
        return {"starts": cfg.starts, "angles": cfg.angles, "bisections": cfg.bisections}

    @property
    def limits(self) -> dict[str, tuple[float, float]]:
        """``joint -> (lower, upper)`` [rad or m]."""
        return {j: (lo, hi) for j, lo, hi in zip(self.joints, self.lower, self.upper, strict=True)}


@dataclass(frozen=True)
class Strandings:
    """Lock-angle intervals that strand targets, pooled over sweeps (they may overlap), sorted
    by target, joint and lowest angle.

    Attributes:
        targets, joints: How many targets and joints there are.
        target, joint: The target and the locked joint of each interval ``(K,)``.
        lowest, highest: Each interval's ends ``(K,)`` [rad or m].
    """

    targets: int
    joints: int
    target: NDArray[np.int64] = field(repr=False)
    joint: NDArray[np.int64] = field(repr=False)
    lowest: NDArray[np.float64] = field(repr=False)
    highest: NDArray[np.float64] = field(repr=False)

    @classmethod
    def of(
        cls,
        targets: int,
        joints: int,
        target: Sequence[int] | NDArray,
        joint: Sequence[int] | NDArray,
        lowest: Sequence[float] | NDArray,
        highest: Sequence[float] | NDArray,
    ) -> Strandings:
        """The intervals in any order, sorted."""
        t = np.asarray(target, dtype=np.int64)
        j = np.asarray(joint, dtype=np.int64)
        a, b = np.asarray(lowest, dtype=float), np.asarray(highest, dtype=float)
        order = np.lexsort((a, j, t))
        return cls(targets, joints, t[order], j[order], a[order], b[order])

    def clear(self, lo: NDArray, hi: NDArray) -> NDArray[np.bool_]:
        """``(T,)``: no interval meets the box's open ranges ``(lo_j, hi_j)`` [rad or m]."""
        bad = (self.lowest < hi[self.joint]) & (self.highest > lo[self.joint])
        out = np.ones(self.targets, dtype=bool)
        out[self.target[bad]] = False
        return out

    def shares(self, lo: NDArray, hi: NDArray) -> NDArray[np.float64]:
        """``(T, n)``: the share of each joint's range ``[lo_j, hi_j]`` that the union of a
        target's intervals for that joint leaves free (docs/theory.md §10); for a range of
        width 0, 1 unless an interval holds its angle, then 0."""
        width = np.broadcast_to(hi - lo, (self.targets, self.joints))
        if not len(self.target):
            return np.ones(width.shape)
        a = np.clip(self.lowest, lo[self.joint], hi[self.joint])
        b = np.clip(self.highest, lo[self.joint], hi[self.joint])
        key = self.target * self.joints + self.joint
        # the union's length per (target, joint): each interval adds what lies past the
        # highest end of the ones before it in its group (sorted by their lowest ends)
        span = float(np.max(hi) - np.min(lo)) + 1.0
        reach = np.maximum.accumulate(b + key * span) - key * span
        before = np.concatenate(([-np.inf], reach[:-1]))
        first = np.concatenate(([True], key[1:] != key[:-1]))
        before[first] = -np.inf
        added = np.maximum(0.0, b - np.maximum(a, before))
        covered = np.bincount(key, weights=added, minlength=self.targets * self.joints)
        with np.errstate(divide="ignore", invalid="ignore"):
            out = 1.0 - np.minimum(covered.reshape(width.shape) / width, 1.0)
        point = (self.lowest <= lo[self.joint]) & (self.highest >= hi[self.joint])
        held = np.bincount(key[point], minlength=self.targets * self.joints) > 0
        return np.where(width > 0, out, np.where(held.reshape(width.shape), 0.0, 1.0))


def box_completion(
    strandings: Strandings,
    healthy: NDArray[np.bool_],
    lo: NDArray,
    hi: NDArray,
    probabilities: Sequence[float],
) -> NDArray[np.float64]:
    """``(T,)``: P(complete | t) for the box ``[lo, hi]`` [rad or m] (docs/theory.md §10),
    each joint's share from the intervals (:meth:`Strandings.shares`).

    Args:
        strandings: The intervals that strand each target, per joint.
        healthy: ``(T,)``: the healthy arm reaches the target inside the box.
        lo, hi: The box ``(n,)``.
        probabilities: ``(n,)`` failure probabilities.
    """
    return completion_probability(healthy, strandings.shares(lo, hi), probabilities)


class _Knowledge:
    """What the sweeps have shown: stranding intervals (target, joint, lowest, highest) and
    witness poses per target, pooled over every sweep."""

    def __init__(self, T: int, n: int) -> None:
        self.T, self.n = T, n
        self.never = np.zeros(T, dtype=bool)  # unreachable even with the whole ranges
        self.it: list[int] = []
        self.ij: list[int] = []
        self.ia: list[float] = []
        self.ib: list[float] = []
        self.pool: list[list[NDArray[np.float64]]] = [[] for _ in range(T)]

    def add(self, result: ReachResult, survey: bool) -> None:
        for t, target in enumerate(result.targets):
            if not target.reachable:
                if survey:
                    self.never[t] = True
                continue
            assert target.witness is not None
            self.pool[t].append(target.witness)
            for j in target.joints:
                for a, b in j.intervals:
                    self.it.append(t)
                    self.ij.append(j.joint)
                    self.ia.append(a)
                    self.ib.append(b)
                ok = np.flatnonzero(j.reachable)
                self.pool[t].extend(j.witnesses[ok[:: max(1, len(ok) // 4)]])

    def strandings(self) -> Strandings:
        return Strandings.of(self.T, self.n, self.it, self.ij, self.ia, self.ib)

    def pooled(self) -> list[NDArray[np.float64]]:
        return [np.array(p) if p else np.empty((0, self.n)) for p in self.pool]


class _Scorer:
    """The search's score for a box: with ``area``, the targets whose intervals all miss it and
    that the healthy arm reaches inside it; with failure probabilities, the mean
    P(complete | t) over the targets (0 for one not reached inside the box)."""

    def __init__(
        self,
        arm: Arm,
        targets: NDArray,
        know: _Knowledge,
        settings: ReachSettings,
        active: ActiveConstraints,
        probabilities: tuple[float, ...] | None = None,
    ) -> None:
        self.arm, self.targets, self.settings, self.active = arm, targets, settings, active
        self.strandings = know.strandings()
        self.never = know.never
        self.pool = know.pooled()
        self.stacked: tuple[NDArray, NDArray[np.int64]] | None = None  # the pool, row by row
        self.probabilities = probabilities
        self.evaluations = 0

    def clear(self, lo: NDArray, hi: NDArray) -> NDArray[np.bool_]:
        """Targets whose stranding intervals all miss the box."""
        return self.strandings.clear(lo, hi) & ~self.never

    def score(self, lo: NDArray, hi: NDArray) -> float:
        self.evaluations += 1
        if self.probabilities is None:
            return int(self.inside(np.flatnonzero(self.clear(lo, hi)), lo, hi).sum())
        return float(np.mean(self.completion(lo, hi)))

    def completion(self, lo: NDArray, hi: NDArray) -> NDArray[np.float64]:
        """``(T,)``: P(complete | t) in the box, from the intervals known."""
        assert self.probabilities is not None
        want = np.flatnonzero(~self.never)
        healthy = np.zeros(len(self.targets), dtype=bool)
        healthy[want[self.inside(want, lo, hi)]] = True
        return box_completion(self.strandings, healthy, lo, hi, self.probabilities)

    def inside(self, want: NDArray[np.int64], lo: NDArray, hi: NDArray) -> NDArray[np.bool_]:
        """Which of the targets ``want`` the healthy arm reaches inside the box."""
        blo, bhi = np.maximum(lo, self.active.lower), np.minimum(hi, self.active.upper)
        ok = self.pooled_inside(blo, bhi)[want]
        ask = np.flatnonzero(~ok).tolist()
        if ask and np.all(blo <= bhi):
            idx = want[ask]
            guess = np.array(
                [
                    self.pool[t][0] if len(self.pool[t]) else [np.nan] * self.arm.n
                    for t in idx.tolist()
                ]
            )
            hit, wit = healthy_reach(
                self.arm,
                self.targets[idx],
                blo,
                bhi,
                settings=self.settings,
                active=self.active,
                guesses=guess,
            )
            for k, t, h, w in zip(ask, idx.tolist(), hit, wit, strict=True):
                if h:
                    ok[k] = True
                    self.pool[t] = np.vstack([self.pool[t], w[None]])
                    self.stacked = None
        return ok

    def pooled_inside(self, blo: NDArray, bhi: NDArray) -> NDArray[np.bool_]:
        """``(T,)``: a pooled witness of the target lies in the box (to 1e-9)."""
        if self.stacked is None:
            owner = np.repeat(np.arange(len(self.pool)), [len(p) for p in self.pool])
            rows = np.vstack(self.pool) if len(owner) else np.empty((0, self.arm.n))
            self.stacked = (rows, owner)
        rows, owner = self.stacked
        hit = np.all((rows >= blo - 1e-9) & (rows <= bhi + 1e-9), axis=1)
        out = np.zeros(len(self.pool), dtype=bool)
        out[owner[hit]] = True
        return out


def _coordinate(
    scorer: _Scorer, lo: NDArray, hi: NDArray, free: NDArray[np.int64], limits: tuple, budget: int
) -> tuple[NDArray, NDArray, float]:
    """Move one bound at a time by each step, keeping a move that raises the score, or that
    widens the box and keeps it (the arm gets more room before a failure)."""
    best = scorer.score(lo, hi)
    lim_lo, lim_hi = limits
    for step in STEPS:
        improved = True
        while improved and scorer.evaluations < budget:
            improved = False
            for j in free.tolist():
                for side, sign in ((0, -1), (0, 1), (1, -1), (1, 1)):
                    if scorer.evaluations >= budget:
                        break
                    a, b = lo.copy(), hi.copy()
                    if side == 0:
                        a[j] = np.clip(a[j] + sign * step, lim_lo[j], b[j] - MIN_WIDTH)
                    else:
                        b[j] = np.clip(b[j] + sign * step, a[j] + MIN_WIDTH, lim_hi[j])
                    if a[j] == lo[j] and b[j] == hi[j]:
                        continue
                    s = scorer.score(a, b)
                    wider = b[j] - a[j] > hi[j] - lo[j]
                    if s > best or (s == best and wider):  # on a tie, the roomier box
                        lo, hi, best, improved = a, b, s, True
    return lo, hi, best


def _seed(know: _Knowledge, lower: NDArray, upper: NDArray, free: NDArray[np.int64]) -> tuple:
    """Each free joint's range around the angle that strands the fewest targets (the nearer
    to its median witness angle on a tie), 0.6 rad wide."""
    st = know.strandings()
    it, ij, ia, ib = st.target, st.joint, st.lowest, st.highest
    lo, hi = lower.copy(), upper.copy()
    pooled = [p for p in know.pooled() if len(p)]
    median = np.median(np.vstack(pooled), axis=0) if pooled else 0.5 * (lower + upper)
    for j in free.tolist():
        grid = np.linspace(lower[j], upper[j], 121)
        mine = ij == j
        count = np.array(
            [len(set(it[mine & (ia <= g) & (ib >= g)].tolist())) for g in grid.tolist()]
        )
        pick = np.flatnonzero(count == count.min())
        c = grid[pick[np.argmin(np.abs(grid[pick] - median[j]))]]
        lo[j], hi[j] = max(lower[j], c - 0.3), min(upper[j], c + 0.3)
    return lo, hi


def _free(
    ranges: tuple[LockRange, ...], fixed: Mapping[str, object], p: tuple[float, ...] | None
) -> NDArray[np.int64]:
    """The searched joints, the likeliest to fail first when probabilities weigh them."""
    free = np.array([i for i, r in enumerate(ranges) if r.name not in fixed], dtype=np.int64)
    if p is not None:
        free = free[np.argsort([-p[i] for i in free.tolist()], kind="stable")]
    return free


def _seeds(
    arm: Arm,
    know: _Knowledge,
    limits: tuple[NDArray, NDArray],
    free: NDArray[np.int64],
    p: tuple[float, ...] | None,
    start: Mapping[str, tuple[float, float]] | None,
    fixed: Mapping[str, tuple[float, float]],
) -> list[tuple[NDArray, NDArray]]:
    """The boxes the first round's search starts from: the survey's (:func:`_seed`), with
    probabilities the one that narrows only the likeliest joints, and the given ``start``."""
    seeds = [_seed(know, *limits, free)]
    if p is not None:
        seeds += _likely_seed(seeds[0], limits, free, p)
    if start:
        box = lock_ranges(arm, {**dict(start), **fixed})
        seeds.append((np.array([r.lower for r in box]), np.array([r.upper for r in box])))
    return seeds


def _likely_seed(
    seed: tuple[NDArray, NDArray],
    limits: tuple[NDArray, NDArray],
    free: NDArray[np.int64],
    p: tuple[float, ...],
) -> list[tuple[NDArray, NDArray]]:
    """For the probability objective: the seed's ranges for the joints likeliest to fail
    (within a tenth of the likeliest), the whole ranges for the others, whose failures weigh
    little and whose room helps the healthy arm (none when that is the seed itself)."""
    lo, hi = seed[0].copy(), seed[1].copy()
    top = max(p) if p else 0.0
    for j in free.tolist():
        if p[j] < 0.1 * top or top == 0.0:
            lo[j], hi[j] = limits[0][j], limits[1][j]
    same = np.array_equal(lo, seed[0]) and np.array_equal(hi, seed[1])
    return [] if same else [(lo, hi)]


def design_memory(
    targets: int, n: int, settings: ReachSettings
) -> contextlib.AbstractContextManager[None]:
    """The sweeps' verdicts and witnesses, and the pool of poses: an allocation of them that
    fails says so, with their size (each target keeps, per joint, the lock angles of the grid
    and the bisections with a witness pose each: 8 bytes a number).

    Raises:
        OutOfMemoryError: from the block, for a ``MemoryError`` (naming the targets, the bytes
            and the way out, `cell_size` or `region`).
    """
    points = settings.angles * (1 + settings.bisections)
    nbytes = float(targets) * n * points * (n + 2) * 8 * 2  # a sweep, and the pool
    return allocating(
        f"the design's {targets:.3g} targets x {n} joints x {points} lock angles",
        nbytes,
        "use larger cubes (`cell_size`) or a smaller `region`",
        parameter="cell_size",
        related=("region",),
    )


def design_spatial_limits(
    arm: Arm,
    targets: NDArray[np.float64],
    *,
    grid: Grid | None = None,
    fixed: Mapping[str, tuple[float, float]] | None = None,
    start: Mapping[str, tuple[float, float]] | None = None,
    constraints: Constraints | None = None,
    search: ReachSettings | None = None,
    final: ReachSettings | None = None,
    rounds: int = 2,
    evaluations: int = 120,
    objective: Objective = "area",
    probabilities: Sequence[float] | None = None,
    progress: Callable[[str], None] | None = None,
) -> SpatialDesign:
    """Artificial limits that maximise the failure-tolerant targets of a spatial arm, or the
    mean probability of completing the task over them.

    Args:
        arm: The arm in a position (or pose) task.
        targets: Targets ``(T, d)`` in the task's goal columns [m, rad].
        grid: The region's grid when the targets are its cell centres (for volumes).
        fixed: Ranges kept as given, ``joint -> (lo, hi)`` [rad or m].
        start: A box the search also starts from (e.g. a narrowed elbow), ``joint -> (lo, hi)``.
        constraints: Limit margins and the cell, as for :func:`reach_targets`.
        search: The cheaper effort of the survey, the search and the confirmations.
        final: The effort of the verdict (default: reach's).
        rounds: Confirmation sweeps, each followed by a new search.
        evaluations: Boxes the coordinate search may score in each round.
        objective: ``"area"``: the failure-tolerant targets; ``"probability"``: the mean
            P(complete | t) over the targets (docs/theory.md §10), each joint failing with its
            probability and locking at an angle uniform over its range.
        probabilities: ``(n,)`` failure probabilities (the ``probability`` objective; default
            0), checked by :func:`ftarm.failure.completion.check_probabilities`.
        progress: Called with a line about each stage.

    Raises:
        JointNotFoundError, LockRangeError: for a fixed range that is not a joint's or leaves
            its limits.
        InvalidInputError: for an unknown objective or probabilities not one per joint.
    """
    t0 = time.perf_counter()
    say = progress or (lambda _line: None)
    fixed = dict(fixed or {})
    p = _probabilities(arm, objective, probabilities)
    ranges = lock_ranges(arm, fixed)  # refuses bad fixed ranges first
    lock_ranges(arm, start)
    cfg = search or ReachSettings(angles=6, bisections=3, starts=8)
    last = final or ReachSettings()
    active = resolve(arm, constraints)
    lower = np.array([r.lower for r in ranges])
    upper = np.array([r.upper for r in ranges])
    free = _free(ranges, fixed, p)
    know = _Knowledge(len(targets), arm.n)
    with design_memory(len(targets), arm.n, max(cfg, last, key=lambda c: c.angles)):
        survey = reach_targets(arm, targets, lock=fixed, settings=cfg, constraints=constraints)
        know.add(survey, survey=True)
        say(f"survey: {survey.reachable_count} reachable, {survey.tolerant_count} tolerant")
        seeds = _seeds(arm, know, (lower, upper), free, p, start, fixed)
        rounds_of = _Rounds(arm, targets, ranges, constraints, cfg, active, (lower, upper), free, p)
        lo, hi, predicted, confirmed, spent = rounds_of.run(know, seeds, rounds, evaluations, say)
        result = reach_targets(
            arm,
            targets,
            lock=_as_lock(ranges, lo, hi),
            settings=last,
            constraints=constraints,
            grid=grid,
            source="region" if grid is not None else "given",
            healthy_in_ranges=True,
        )
    say(f"verdict: {result.tolerant_count} tolerant at the full effort")
    return SpatialDesign(
        joints=tuple(arm.joint_names),
        lower=tuple(float(v) for v in lo),
        upper=tuple(float(v) for v in hi),
        result=result,
        search=cfg,
        evaluations=spent,
        confirmed=tuple(confirmed),
        predicted=predicted,
        seconds=time.perf_counter() - t0,
        objective=objective,
        probabilities=p,
    )


def _probabilities(
    arm: Arm, objective: str, probabilities: Sequence[float] | None
) -> tuple[float, ...] | None:
    """The probabilities the search weighs (``None`` for the ``area`` objective)."""
    if objective not in ("area", "probability"):
        raise InvalidInputError(
            f"`objective` must be area or probability, got {objective!r}", parameter="objective"
        )
    if objective == "area":
        return None
    p = tuple(float(v) for v in (probabilities or [0.0] * arm.n))
    if len(p) != arm.n:
        raise InvalidInputError(
            f"`probabilities` has {len(p)} values for {arm.name}'s {arm.n} joints; give one "
            "per joint",
            parameter="probabilities",
        )
    return p


@dataclass(frozen=True)
class _Rounds:
    """The search and its confirmation sweeps, round after round."""

    arm: Arm
    targets: NDArray[np.float64]
    ranges: tuple[LockRange, ...]
    constraints: Constraints | None
    cfg: ReachSettings
    active: ActiveConstraints
    limits: tuple[NDArray, NDArray]
    free: NDArray[np.int64]
    probabilities: tuple[float, ...] | None = None

    def run(
        self,
        know: _Knowledge,
        seeds: list[tuple[NDArray, NDArray]],
        rounds: int,
        evaluations: int,
        say: Callable[[str], None],
    ) -> tuple[NDArray, NDArray, float, list[float], int]:
        """The box with the best objective in a confirmation (the most tolerant targets, or
        the highest mean P(complete)), the search's score for it, every confirmation's value
        and the boxes scored."""
        best: tuple[float, NDArray, NDArray, float] | None = None
        confirmed: list[float] = []
        spent = 0
        for _ in range(max(1, rounds)):
            scorer = _Scorer(
                self.arm, self.targets, know, self.cfg, self.active, self.probabilities
            )
            found = []
            for k, (a, b) in enumerate(seeds):
                # the budget is the round's; with the probability objective each seed but the
                # last stops at its share of it, so that every seed is searched
                budget = evaluations
                if self.probabilities is not None and k < len(seeds) - 1:
                    budget = min(evaluations, scorer.evaluations + evaluations // len(seeds))
                found.append(_coordinate(scorer, a, b, self.free, self.limits, budget))
            spent += scorer.evaluations
            lo, hi, predicted = max(found, key=lambda f: f[2])
            check = reach_targets(
                self.arm,
                self.targets,
                lock=_as_lock(self.ranges, lo, hi),
                settings=self.cfg,
                constraints=self.constraints,
                healthy_in_ranges=True,
            )
            know.add(check, survey=False)
            value = self._value(check)
            confirmed.append(value)
            say(f"search: {predicted:g} predicted, {value:g} confirmed")
            if best is None or value > best[0]:
                best = (value, lo, hi, predicted)
            seeds = [(best[1], best[2])]
        assert best is not None
        return best[1], best[2], best[3], confirmed, spent

    def _value(self, check: ReachResult) -> float:
        """A confirmation's objective: tolerant targets, or mean P(complete)."""
        if self.probabilities is None:
            return check.tolerant_count
        mean = reach_completion(check, self.probabilities).mean
        return 0.0 if mean is None else mean


def _as_lock(
    ranges: tuple[LockRange, ...], lo: NDArray, hi: NDArray
) -> dict[str, tuple[float, float]]:
    return {r.name: (float(a), float(b)) for r, a, b in zip(ranges, lo, hi, strict=True)}
