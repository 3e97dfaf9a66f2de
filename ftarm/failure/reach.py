r"""After the failure: which targets the arm can still reach with a joint locked at any angle.

A joint may freeze at any angle of its *lock range* (by default its limits; a user narrows it
to the range the joint really uses in the task). For a target, a locked joint f and a lock
angle :math:`\theta`, the question is whether the other joints, within their limits, put the
tip on the target. A target is **failure tolerant** when the answer is yes for every joint and
every angle of its range (the failure-tolerant workspace of Lewis and Maciejewski, 1997).

How it is decided, per target:

1. **Healthy**: a target that the distance bound (:mod:`ftarm.failure.bounds`) puts out of
   reach is certified unreachable. Otherwise batched inverse kinematics
   (:func:`ftarm.arm.ik.solve_ik`) from a first guess (a map's pose, when there is one) and
   then from the same scrambled Sobol starts for every target, in growing groups, until one
   reaches it. Its solution is the healthy witness.
2. **Lines**: for every joint, the lock angles are seeded with the joint's angle in the
   healthy witness (a reachable angle with no search), laid on a grid of N angles, continued
   from reachable neighbours, refined by bisection where the verdict changes and seeded again
   from the witnesses of the other joints (:mod:`ftarm.failure.lines`).

Every "reachable" comes with a witness pose: joint f at exactly the lock angle, every joint
within its limits, and the tip on the target within the tolerance, checked again with
Pinocchio's forward kinematics. "Unreachable" is a search verdict (:data:`SEARCH`): no start
reached the target within the stated number of starts and iterations; or a proof
(:data:`CERTIFIED`) by the distance bound. A stranded interval of lock angles runs between the
midpoints of the last brackets, so its ends are known to within half the final bracket (the
angle resolution that the result states).

The targets are cut into chunks of :data:`CHUNK_TARGETS`, fixed by the problem; each chunk is
a pure function of the arm, its targets and the settings, and runs through an executor
(:mod:`ftarm.executor`), in this process or on a Dask cluster, with the same answer.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import LIMIT_TOL, Arm, SobolPoints
from ftarm.arm.ik import Goals, IKSettings, goal_columns, placement_errors, solve_ik
from ftarm.arm.portable import PortableArm, as_arm, ship
from ftarm.cell.constraints import ActiveConstraints, Constraints, resolve
from ftarm.checks import is_count
from ftarm.defaults import DEFAULT_REACH_STARTS
from ftarm.exceptions import InvalidInputError, JointNotFoundError, LockRangeError, suggest
from ftarm.executor import Chunk, Executor, plan_chunks
from ftarm.executor import resolve as resolve_executor
from ftarm.failure.bounds import DistanceBound
from ftarm.failure.clearance import gain_clearance
from ftarm.failure.lines import BISECTION_STARTS, LockLines, Proof
from ftarm.workmap.grid import Grid

#: Targets per chunk of a reach sweep (the plan depends on the number of targets only).
CHUNK_TARGETS = 32

#: Default number of lock angles per joint, of bisections per change, of Sobol starts.
DEFAULT_ANGLES = 12
DEFAULT_BISECTIONS = 5
DEFAULT_STARTS = DEFAULT_REACH_STARTS

#: The verdict of an unreachable target or stranding interval that no start of the search
#: reached (within its effort: starts, angles, bisections); it may still be reachable.
SEARCH = "search"

#: The verdict of one that a distance bound proves (:mod:`ftarm.failure.bounds`): out of
#: reach by more than the tolerance (an interval: except within the resolution of its ends).
CERTIFIED = "certified"


@dataclass(frozen=True)
class LockRange:
    """The angles at which one joint may lock.

    Attributes:
        joint: Index of the joint in the arm's joints.
        name: Its name.
        lower: Lowest lock angle [rad or m].
        upper: Highest lock angle [rad or m].
        narrowed: Whether the range is narrower than the joint's limits.
    """

    joint: int
    name: str
    lower: float
    upper: float
    narrowed: bool

    def grid(self, count: int) -> NDArray[np.float64]:
        """``count`` angles evenly spaced over the range, both ends included (the middle for
        ``count == 1`` or a range of one angle)."""
        if count == 1 or self.upper == self.lower:
            return np.array([0.5 * (self.lower + self.upper)])
        return np.linspace(self.lower, self.upper, count)

    @property
    def span(self) -> float:
        """Width of the range [rad or m]."""
        return self.upper - self.lower

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``joint`` (name), ``lower``, ``upper``, ``narrowed``."""
        return {
            "joint": self.name,
            "lower": self.lower,
            "upper": self.upper,
            "narrowed": self.narrowed,
        }


def lock_ranges(
    arm: Arm, ranges: Mapping[str, tuple[float, float]] | None = None
) -> tuple[LockRange, ...]:
    """Every joint's lock range: its limits, or the narrower range given for it.

    Args:
        arm: The arm.
        ranges: ``joint name -> (lowest, highest)`` lock angle [rad or m].

    Returns:
        One :class:`LockRange` per joint, root to tip.

    Raises:
        JointNotFoundError: for a name that is not an arm joint (listing the joints).
        LockRangeError: for a range with ``lowest > highest``, a value that is not finite, or
            one outside the joint's limits (the error carries the joint, range and limits).
    """
    given = dict(ranges or {})
    for name in given:
        if name not in arm.joint_names:
            raise JointNotFoundError(
                f"{name!r} is not a joint of {arm.name}; "
                f"{suggest(name, arm.joint_names, limit=len(arm.joint_names))}"
            )
    out = []
    for i, name in enumerate(arm.joint_names):
        lo_lim, hi_lim = float(arm.kin.lower[i]), float(arm.kin.upper[i])
        if name not in given:
            out.append(LockRange(i, name, lo_lim, hi_lim, False))
            continue
        lo, hi = (float(v) for v in given[name])
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise LockRangeError(name, lo, hi, lo_lim, hi_lim, "is not a pair of finite numbers")
        if lo > hi:
            raise LockRangeError(name, lo, hi, lo_lim, hi_lim, "has its lowest above its highest")
        if lo < lo_lim - LIMIT_TOL or hi > hi_lim + LIMIT_TOL:
            unit = "m" if arm.kin.prismatic[i] else "rad"
            raise LockRangeError(name, lo, hi, lo_lim, hi_lim, "leaves the joint's limits", unit)
        lo, hi = max(lo, lo_lim), min(hi, hi_lim)
        out.append(LockRange(i, name, lo, hi, lo > lo_lim or hi < hi_lim))
    return tuple(out)


@dataclass(frozen=True)
class ReachSettings:
    """How the lock angles are laid out and how hard each verdict searches.

    Attributes:
        angles: Lock angles per joint on the grid (at least 1).
        bisections: Bisections of each bracket where reachability changes.
        starts: Sobol starts tried before a target is called unreachable (besides the warm
            starts: the healthy witness and the neighbouring angles' witnesses).
        seed: Seed of the Sobol starts.
        ik: Iterations and tolerances of each inverse-kinematics run (by default, joints
            whose limits span a whole turn wrap: only where the arm can be matters here).
    """

    angles: int = DEFAULT_ANGLES
    bisections: int = DEFAULT_BISECTIONS
    starts: int = DEFAULT_STARTS
    seed: int = 0
    ik: IKSettings = field(default_factory=lambda: IKSettings(wrap=True))

    def __post_init__(self) -> None:
        if not is_count(self.angles, 1):
            raise InvalidInputError(
                f"the number of lock angles must be at least 1, got {self.angles!r}"
            )
        if self.bisections < 0:
            raise InvalidInputError(f"bisections must be 0 or more, got {self.bisections}")
        if self.starts < 1:
            raise InvalidInputError(f"starts must be at least 1, got {self.starts}")


@dataclass(frozen=True)
class JointReach:
    """One locked joint's verdicts at one target.

    Attributes:
        joint: Index of the locked joint.
        angles: Lock angles tried, sorted ``(S,)`` [rad or m]: the grid and the bisections.
        reachable: Verdict at each angle ``(S,)``.
        witnesses: Witness poses ``(S, n)`` [rad or m], NaN rows where unreachable.
        intervals: Lock-angle intervals that strand the target, ``(lowest, highest)``.
        verdicts: How each interval is known (:data:`SEARCH` or :data:`CERTIFIED`).
    """

    joint: int
    angles: NDArray[np.float64] = field(repr=False)
    reachable: NDArray[np.bool_] = field(repr=False)
    witnesses: NDArray[np.float64] = field(repr=False)
    intervals: tuple[tuple[float, float], ...]
    verdicts: tuple[str, ...] = ()

    @property
    def stranded_length(self) -> float:
        """Total width of the stranding intervals [rad or m]."""
        return float(sum(b - a for a, b in self.intervals))


@dataclass(frozen=True)
class TargetReach:
    """What the arm can still do at one target.

    Attributes:
        target: The target, in the task's goal columns [m, rad].
        reachable: Whether the healthy arm reaches it.
        witness: The healthy witness pose [rad or m], or ``None``.
        joints: One :class:`JointReach` per joint (none when the target is unreachable).
        runs: Inverse-kinematics runs spent on this target.
        verdict: For an unreachable target, how it is known (:data:`SEARCH` or
            :data:`CERTIFIED`); ``None`` for a reachable one.
    """

    target: tuple[float, ...]
    reachable: bool
    witness: NDArray[np.float64] | None = field(repr=False)
    joints: tuple[JointReach, ...] = field(repr=False)
    runs: int
    verdict: str | None = None

    @property
    def tolerant(self) -> bool:
        """Reachable, and reachable for every joint locked at every angle of its range."""
        return self.reachable and all(not j.intervals for j in self.joints)

    @property
    def stranded_by(self) -> tuple[JointReach, ...]:
        """The joints with lock angles that strand the target."""
        return tuple(j for j in self.joints if j.intervals)


# --------------------------------------------------------------------------------------------
# The search
# --------------------------------------------------------------------------------------------


def start_groups(count: int) -> list[tuple[int, int]]:
    """Ranges of Sobol starts tried together: 1, then 3, then 12, ... (x4), up to ``count``."""
    groups, lo, hi = [], 0, 1
    while lo < count:
        hi = min(hi, count)
        groups.append((lo, hi))
        lo, hi = hi, 4 * hi
    return groups


class _Search:
    """Verdicts for batches of queries (target, locked joint, angle): warm starts, then Sobol
    starts in growing groups; the first start (in order) that reaches the target wins."""

    def __init__(
        self,
        arm: Arm,
        goals: Goals,
        settings: ReachSettings,
        active: ActiveConstraints,
        bounds: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    ) -> None:
        self.arm = arm
        self.goals = goals
        self.settings = settings
        self.bounds = (active.lower, active.upper) if bounds is None else bounds
        self.clear = None if active.clearance is None else active.clearance.passes
        self.active = active
        self.repaired = 0  # queries that gained clearance in the null space
        self.unclear: dict[int, NDArray[np.float64]] = {}  # first hit too close, per query
        lo, hi = self.bounds
        self.starts = SobolPoints(arm.n, settings.seed).draw(settings.starts, lo, hi)
        self.groups = start_groups(settings.starts)
        self.runs = np.zeros(len(goals), dtype=np.int64)

    def solve(
        self,
        goal: NDArray[np.int64],
        joint: NDArray[np.int64],
        angle: NDArray[np.float64],
        warm: NDArray[np.float64],
        cold: bool | int,
    ) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        """Verdicts and witnesses of queries; ``warm (Q, W, n)`` holds NaN rows for none;
        ``cold``: the Sobol starts follow (``True``: all; a number: at most that many)."""
        count = len(goal)
        solved = np.zeros(count, dtype=bool)
        witness = np.full((count, self.arm.n), np.nan)
        if count == 0:
            return solved, witness
        self.unclear = {}
        qi, wi = np.nonzero(np.all(np.isfinite(warm), axis=2))
        self._try(goal, joint, angle, qi, warm[qi, wi], solved, witness)
        limit = self.settings.starts if cold is True else int(cold)
        if limit > 0:
            for lo, hi in self.groups:
                todo = np.flatnonzero(~solved)
                if todo.size == 0 or lo >= limit:
                    break
                hi = min(hi, limit)
                k = hi - lo
                self._try(
                    goal,
                    joint,
                    angle,
                    np.repeat(todo, k),
                    np.tile(self.starts[lo:hi], (todo.size, 1)),
                    solved,
                    witness,
                )
        if self.clear is not None:
            self._repair(goal, joint, solved, witness)
        return solved, witness

    def _try(
        self,
        goal: NDArray[np.int64],
        joint: NDArray[np.int64],
        angle: NDArray[np.float64],
        query: NDArray[np.int64],
        Q0: NDArray[np.float64],
        solved: NDArray[np.bool_],
        witness: NDArray[np.float64],
    ) -> None:
        """Run one start per entry of ``query`` (sorted), and keep each query's first success
        (with a cell: the first that is also clear of the arm itself and the cell)."""
        if query.size == 0:
            return
        Q0 = np.array(Q0, dtype=float, copy=True)
        lock = joint[query]
        rows = np.flatnonzero(lock >= 0)
        Q0[rows, lock[rows]] = angle[query][rows]
        sol = solve_ik(
            self.arm,
            self.goals.take(goal[query]),
            Q0,
            locked=lock,
            settings=self.settings.ik,
            bounds=self.bounds,
        )
        np.add.at(self.runs, goal[query], 1)
        hit = np.flatnonzero(sol.solved & ~solved[query])
        if self.clear is not None:
            hit = self._clear_hits(query, hit, sol.q)
        first_q, first = np.unique(query[hit], return_index=True)
        solved[first_q] = True
        witness[first_q] = sol.q[hit[first]]

    def _clear_hits(
        self, query: NDArray[np.int64], hit: NDArray[np.int64], Q: NDArray[np.float64]
    ) -> NDArray[np.int64]:
        """The hits that are clear: per query the first clear one (later ones are tested only
        then). A query's first hit that is not clear is kept aside for :meth:`_repair`."""
        assert self.clear is not None
        keep, done = [], set()
        for h in hit.tolist():
            qi = int(query[h])
            if qi in done:
                continue
            if self.clear(Q[h]):
                keep.append(h)
                done.add(qi)
            else:
                self.unclear.setdefault(qi, Q[h].copy())
        return np.array(keep, dtype=np.int64)

    def _repair(
        self,
        goal: NDArray[np.int64],
        joint: NDArray[np.int64],
        solved: NDArray[np.bool_],
        witness: NDArray[np.float64],
    ) -> None:
        """Queries that no start reached clear, but some reached too close: that pose moves in
        the null space of the task to gain clearance
        (:func:`ftarm.failure.clearance.gain_clearance`), once per query."""
        pending, self.unclear = self.unclear, {}
        todo = np.array(sorted(q for q in pending if not solved[q]), dtype=np.int64)
        if todo.size == 0 or self.active.clearance is None:
            return
        Q = np.array([pending[q] for q in todo.tolist()])
        ok, moved = gain_clearance(
            self.arm,
            self.active,
            self.goals.take(goal[todo]),
            Q,
            joint[todo],
            self.settings.ik,
            self.bounds,
        )
        solved[todo[ok]] = True
        witness[todo[ok]] = moved[ok]
        self.repaired += int(ok.sum())


@dataclass(frozen=True)
class ReachProblem:
    """Everything a chunk of a reach sweep needs (sent once to every worker).

    Attributes:
        arm: The arm (or its portable form, on a cluster).
        targets: All targets ``(T, d)`` in the task's goal columns [m, rad].
        guesses: A first guess of a healthy pose per target ``(T, n)``, NaN rows for none.
        ranges: Every joint's lock range.
        settings: The grid and the search effort.
        constraints: What a witness satisfies, with the cell and SRDF made explicit.
        margins: Each joint's limit margin, resolved on the client [rad or m].
        healthy_in_ranges: Whether the healthy arm must reach a target with every joint
            inside its lock range (the artificial limits C_A of ``ftarm limits``).
    """

    arm: Arm | PortableArm
    targets: NDArray[np.float64] = field(repr=False)
    guesses: NDArray[np.float64] = field(repr=False)
    ranges: tuple[LockRange, ...]
    settings: ReachSettings
    constraints: Constraints
    margins: NDArray[np.float64] = field(repr=False)
    healthy_in_ranges: bool = False


_PREPARED: dict[int, tuple[ReachProblem, Arm, ActiveConstraints]] = {}


def _prepared(problem: ReachProblem) -> tuple[Arm, ActiveConstraints]:
    """The arm and its constraints in this process, built once per problem (the cache holds
    the problem, so its ``id`` cannot be reused while it is there). Without collisions no
    collision model is built: only the narrowed bounds are needed."""
    hit = _PREPARED.get(id(problem))
    if hit is None:
        arm = as_arm(problem.arm)
        options = problem.constraints
        if options.collisions:
            active = resolve(arm, options)
        else:
            margins = np.asarray(problem.margins, dtype=float)
            lower, upper = arm.kin.lower + margins, arm.kin.upper - margins
            active = ActiveConstraints(options, margins, lower, upper, None, None)
        _PREPARED.clear()
        hit = (problem, arm, active)
        _PREPARED[id(problem)] = hit
    return hit[1], hit[2]


def reach_chunk(problem: ReachProblem, chunk: Chunk) -> tuple[TargetReach, ...]:
    """The verdicts of targets ``[chunk.start, chunk.stop)``: a pure function of its inputs."""
    arm, active = _prepared(problem)
    goals = Goals.of(arm.task, problem.targets[chunk.start : chunk.stop])
    settings = problem.settings
    search = _Search(arm, goals, settings, active)
    T = len(goals)
    bound = DistanceBound.of(arm)
    tol = settings.ik.position_tolerance
    proven = np.zeros(T, dtype=bool)
    if bound is not None:
        proven = bound.healthy_gap(goals.position) > tol
    healthy = np.zeros(T, dtype=bool)
    witness = np.full((T, arm.n), np.nan)
    ask = np.flatnonzero(~proven)  # a proven target needs no search
    guess = problem.guesses[chunk.start : chunk.stop][ask][:, None, :]
    first = search
    if problem.healthy_in_ranges:
        first = _Search(arm, goals, settings, active, box_bounds(problem.ranges, active))
        guess = np.clip(guess, *first.bounds)  # NaN rows stay NaN
    healthy[ask], witness[ask] = first.solve(
        ask, np.full(ask.size, -1, dtype=np.int64), np.zeros(ask.size), guess, cold=True
    )
    if first is not search:
        search.runs += first.runs
    reach_idx = np.flatnonzero(healthy)
    lines = _lines(reach_idx, problem.ranges, settings, arm.n, _base_proof(bound, goals, tol))
    lines.search(search, witness)
    F = len(problem.ranges)
    split = lines.by_line()
    out = []
    for t in range(T):
        joints: tuple[JointReach, ...] = ()
        if healthy[t]:
            k = int(np.searchsorted(reach_idx, t))
            joints = tuple(
                _joint_reach(
                    lines, split, k * F + f, problem.ranges[f], bound, goals.position[t], tol
                )
                for f in range(F)
            )
        out.append(
            TargetReach(
                target=tuple(float(v) for v in goals.values[t]),
                reachable=bool(healthy[t]),
                witness=witness[t].copy() if healthy[t] else None,
                joints=joints,
                runs=int(search.runs[t]),
                verdict=None if healthy[t] else (CERTIFIED if proven[t] else SEARCH),
            )
        )
    return tuple(out)


def box_bounds(
    ranges: Sequence[LockRange], active: ActiveConstraints
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The healthy arm's bounds inside the lock ranges: each joint's range within its limit
    margins (a range wholly inside a margin keeps its middle angle) [rad or m]."""
    lower = np.maximum(active.lower, [r.lower for r in ranges])
    upper = np.minimum(active.upper, [r.upper for r in ranges])
    middle = np.clip([0.5 * (r.lower + r.upper) for r in ranges], active.lower, active.upper)
    empty = lower > upper
    lower[empty], upper[empty] = middle[empty], middle[empty]
    return lower, upper


def healthy_reach(
    arm: Arm,
    targets: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    settings: ReachSettings,
    active: ActiveConstraints,
    guesses: ArrayLike | None = None,
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Which targets the healthy arm reaches with every joint inside ``[lower, upper]`` (and
    clear of itself and its cell, as ``active`` says): the first stage of a reach sweep alone.

    Args:
        arm: The arm.
        targets: Targets ``(T, d)`` in the task's goal columns [m, rad].
        lower, upper: The bounds of every joint ``(n,)`` [rad or m], inside ``active``'s.
        settings: The search effort (its ``starts``).
        active: The resolved constraints.
        guesses: Warm starts ``(T, n)`` (clipped into the bounds), NaN rows for none.

    Returns:
        The verdicts ``(T,)`` (``False``: a search verdict) and the witnesses ``(T, n)``.
    """
    goals = Goals.of(arm.task, np.atleast_2d(np.asarray(targets, dtype=float)))
    T = len(goals)
    bounds = (np.asarray(lower, dtype=float), np.asarray(upper, dtype=float))
    search = _Search(arm, goals, settings, active, bounds)
    warm = np.full((T, arm.n), np.nan) if guesses is None else np.asarray(guesses, dtype=float)
    warm = np.clip(warm, *bounds)[:, None, :]
    idx = np.arange(T, dtype=np.int64)
    return search.solve(idx, np.full(T, -1, dtype=np.int64), np.zeros(T), warm, cold=True)


def _base_proof(bound: DistanceBound | None, goals: Goals, tol: float) -> Proof | None:
    """The distance bound of a locked first joint as a proof for the lines (others: none)."""
    if bound is None:
        return None

    def proven(
        goal: NDArray[np.int64], joint: NDArray[np.int64], angle: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        out = np.zeros(len(angle), dtype=bool)
        base = np.flatnonzero(joint == 0)
        if base.size:
            gap = bound.base_gap(goals.position[goal[base]], angle[base])
            out[base] = gap > tol
        return out

    return proven


def _lines(
    targets: NDArray[np.int64],
    ranges: Sequence[LockRange],
    settings: ReachSettings,
    n: int,
    proven: Proof | None = None,
) -> LockLines:
    """The lines (target, joint) of the reachable targets of a chunk, with their grids."""
    F = len(ranges)
    steps = np.array([r.span / max(1, settings.angles - 1) for r in ranges])
    lines = LockLines(
        np.repeat(targets, F).astype(np.int64),
        np.tile(np.array([r.joint for r in ranges], dtype=np.int64), len(targets)),
        np.tile(np.array([r.lower for r in ranges]), len(targets)),
        np.tile(np.array([r.upper for r in ranges]), len(targets)),
        np.tile(steps / 2**settings.bisections, len(targets)),
        n,
        proven,
    )
    grids = [r.grid(settings.angles) for r in ranges]
    lines.add_grid([grids[f] for _ in range(len(targets)) for f in range(F)])
    return lines


def _joint_reach(
    lines: LockLines,
    split: list[NDArray[np.int64]],
    line: int,
    lock: LockRange,
    bound: DistanceBound | None,
    position: NDArray[np.float64],
    tol: float,
) -> JointReach:
    """The verdicts of one line, sorted by angle (a repeated angle counted once), and how
    each stranding interval is known: certified when the distance bound of a locked first
    joint proves all of it but the resolution at its inner ends."""
    angles, ok, wit = lines.points_of(line, split)
    intervals = stranded_intervals(angles, ok, lock)
    res = float(lines.final[line]) / 2
    verdicts = []
    for a, b in intervals:
        lo = a if a == lock.lower else a + res
        hi = b if b == lock.upper else b - res
        sure = bound is not None and lock.joint == 0 and bound.certifies(position, lo, hi, tol)
        verdicts.append(CERTIFIED if sure else SEARCH)
    return JointReach(lock.joint, angles, ok, wit, intervals, tuple(verdicts))


def stranded_intervals(
    angles: NDArray[np.float64], reachable: NDArray[np.bool_], lock: LockRange
) -> tuple[tuple[float, float], ...]:
    """The runs of unreachable angles as intervals: each end halfway to the neighbouring
    reachable angle, or the end of the lock range.

    Args:
        angles: Sorted lock angles [rad or m].
        reachable: The verdict at each.
        lock: The lock range.
    """
    out = []
    i, S = 0, len(angles)
    while i < S:
        if reachable[i]:
            i += 1
            continue
        j = i
        while j + 1 < S and not reachable[j + 1]:
            j += 1
        lo = lock.lower if i == 0 else 0.5 * (angles[i - 1] + angles[i])
        hi = lock.upper if j == S - 1 else 0.5 * (angles[j] + angles[j + 1])
        out.append((float(lo), float(hi)))
        i = j + 1
    return tuple(out)


# --------------------------------------------------------------------------------------------
# The sweep and its result
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class WitnessCheck:
    """Every witness pose checked again, independently of the search.

    Attributes:
        witnesses: Number of witness poses checked.
        position_error: Largest tip position error [m], from Pinocchio's forward kinematics
            (not the compiled kernel the search used).
        orientation_error: Largest tip orientation error [rad] (0 without angular rows).
        lock_error: Largest distance of a locked joint from its lock angle [rad or m].
        limit_violation: Largest distance of a free joint outside its bounds (the limits
            narrowed by the limit margins) [rad or m].
        ok: Every error within the tolerances and every witness within its bounds. (With
            collisions, the search accepts a witness only once the hull test finds it clear by
            the clearance; hulls contain the meshes.)
    """

    witnesses: int
    position_error: float
    orientation_error: float
    lock_error: float
    limit_violation: float
    ok: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON form, the attributes by name."""
        return {
            "witnesses": self.witnesses,
            "position_error": self.position_error,
            "orientation_error": self.orientation_error,
            "lock_error": self.lock_error,
            "limit_violation": self.limit_violation,
            "ok": self.ok,
        }


def check_witnesses(
    arm: Arm,
    result_targets: Sequence[TargetReach],
    ik: IKSettings,
    active: ActiveConstraints | None = None,
) -> WitnessCheck:
    """Recompute every witness's tip with Pinocchio and check its lock and bounds."""
    goals, poses, locks, angles = [], [], [], []
    for t in result_targets:
        if t.witness is None:
            continue
        goals.append(t.target)
        poses.append(t.witness)
        locks.append(-1)
        angles.append(0.0)
        for j in t.joints:
            for a, ok, w in zip(j.angles, j.reachable, j.witnesses, strict=True):
                if ok:
                    goals.append(t.target)
                    poses.append(w)
                    locks.append(j.joint)
                    angles.append(a)
    if not poses:
        return WitnessCheck(0, 0.0, 0.0, 0.0, 0.0, True)
    Q = np.array(poses)
    rot = np.empty((len(Q), 3, 3))
    pos = np.empty((len(Q), 3))
    for i, q in enumerate(Q):
        rot[i], pos[i] = arm.tip_pose(q)
    _, ep, eo = placement_errors(Goals.of(arm.task, np.array(goals)), rot, pos)
    lock = np.array(locks)
    rows = np.flatnonzero(lock >= 0)
    lock_err = float(np.max(np.abs(Q[rows, lock[rows]] - np.array(angles)[rows]), initial=0.0))
    lower, upper = (
        (arm.kin.lower, arm.kin.upper) if active is None else (active.lower, active.upper)
    )
    free = np.ones(Q.shape, dtype=bool)
    free[rows, lock[rows]] = False  # a locked joint sits at its lock angle, within the limits
    gap = np.maximum(np.maximum(lower - Q, 0.0), np.maximum(Q - upper, 0.0))
    gap[:, arm.kin.continuous] = 0.0
    violation = float(np.max(np.where(free, gap, 0.0), initial=0.0))
    ok = bool(
        np.all(ep <= ik.position_tolerance * (1 + 1e-9))
        and np.all(eo <= ik.orientation_tolerance * (1 + 1e-9))
        and lock_err == 0.0
        and violation == 0.0
    )
    return WitnessCheck(len(Q), float(ep.max()), float(eo.max()), lock_err, violation, ok)


@dataclass(frozen=True)
class ReachResult:
    """What the arm can still reach after a joint locks, over a set of targets.

    Attributes:
        info: Identity keys of the arm (robot, tip, task, length, joint names).
        columns: The goal columns of a target (``x, y, z`` [m], ``roll, pitch, yaw`` [rad]).
        targets: One :class:`TargetReach` per target, in the given order.
        ranges: Every joint's lock range.
        settings: The grid and the search effort.
        check: The forward-kinematics check of every witness.
        constraints: What the witnesses satisfy: ``collisions``, ``clearance`` [m] (or
            ``None``), ``limit_margins`` [rad or m], and the collision model's description.
        grid: The region's grid, for targets laid out over a region (else ``None``).
        source: Where the targets came from (``"file"``, ``"region"``, ``"map"``, ``"given"``).
        healthy_in_ranges: Whether a target counts as reachable only when the healthy arm
            reaches it with every joint inside its lock range.
    """

    info: dict[str, Any]
    columns: tuple[str, ...]
    targets: tuple[TargetReach, ...] = field(repr=False)
    ranges: tuple[LockRange, ...]
    settings: ReachSettings
    check: WitnessCheck
    constraints: dict[str, Any] = field(repr=False)
    grid: Grid | None = field(default=None, repr=False)
    source: str = "given"
    healthy_in_ranges: bool = False

    @property
    def reachable_count(self) -> int:
        """Targets the healthy arm reaches."""
        return sum(t.reachable for t in self.targets)

    @property
    def tolerant_count(self) -> int:
        """Failure-tolerant targets."""
        return sum(t.tolerant for t in self.targets)

    @property
    def tolerant_share(self) -> float | None:
        """Failure-tolerant share of the reachable targets (``None`` when none is reachable)."""
        reach = self.reachable_count
        return self.tolerant_count / reach if reach else None

    def stranded_counts(self) -> list[int]:
        """Per joint: reachable targets that some lock angle of the joint strands."""
        return [
            sum(1 for t in self.targets if t.reachable and t.joints[r.joint].intervals)
            for r in self.ranges
        ]

    def stranded_angle_share(self) -> list[float]:
        """Per joint: the mean over reachable targets of the share of its lock range that
        strands the target (a range of one angle counts as 1 when it strands)."""
        reach = [t for t in self.targets if t.reachable]
        out = []
        for r in self.ranges:
            if not reach:
                out.append(0.0)
                continue
            shares = [
                (t.joints[r.joint].stranded_length / r.span if r.span > 0 else 1.0)
                if t.joints[r.joint].intervals
                else 0.0
                for t in reach
            ]
            out.append(float(np.mean(shares)))
        return out

    @property
    def strands_most(self) -> str | None:
        """The joint that strands the most reachable targets (ties: the larger stranded share
        of its range, then the first); ``None`` when no joint strands any."""
        counts = self.stranded_counts()
        shares = self.stranded_angle_share()
        if not any(counts):
            return None
        best = max(range(len(counts)), key=lambda i: (counts[i], shares[i], -i))
        return self.ranges[best].name

    @property
    def ik_runs(self) -> int:
        """Inverse-kinematics runs of the whole sweep."""
        return sum(t.runs for t in self.targets)

    @property
    def unreachable_verdicts(self) -> int:
        """(target, joint, angle) verdicts of unreachable, over the reachable targets."""
        return sum(int(np.sum(~j.reachable)) for t in self.targets for j in t.joints)

    def angle_resolution(self) -> dict[str, float]:
        """Per joint: half the width of a final bisection bracket [rad or m], the accuracy of
        an interval's end between grid angles."""
        steps = max(1, self.settings.angles - 1)
        return {r.name: (r.span / steps) / 2 ** (self.settings.bisections + 1) for r in self.ranges}

    def effort(self) -> dict[str, int]:
        """The effort behind a search verdict: Sobol ``starts`` at every grid angle and
        ``bisection_starts`` at a bisection's midpoints (besides the warm starts), lock
        ``angles`` per joint on the grid, ``bisections`` per change, ``iterations`` per run."""
        cfg = self.settings
        return {
            "starts": cfg.starts,
            "bisection_starts": min(cfg.starts, BISECTION_STARTS),
            "angles": cfg.angles,
            "bisections": cfg.bisections,
            "iterations": cfg.ik.iterations,
        }

    def verdict(self, kind: str) -> dict[str, Any]:
        """JSON form of a verdict: ``{"verdict": "search", starts, angles, bisections,
        iterations}``, or ``{"verdict": "certified", "by": "distance bound"}``."""
        if kind == CERTIFIED:
            return {"verdict": CERTIFIED, "by": "distance bound"}
        return {"verdict": SEARCH, **self.effort()}

    def verdict_counts(self) -> dict[str, int]:
        """Stranding intervals and unreachable targets by verdict."""
        kinds = [t.verdict for t in self.targets if t.verdict is not None]
        kinds += [v for t in self.targets for j in t.joints for v in j.verdicts]
        return {SEARCH: kinds.count(SEARCH), CERTIFIED: kinds.count(CERTIFIED)}

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (docs/cli.md, ``reach --json``)."""
        names = self.info["joint_names"]
        ik = self.settings.ik
        counts = self.stranded_counts()
        shares = self.stranded_angle_share()
        reach = self.reachable_count
        angular = len(self.columns) > sum(1 for c in self.columns if c in ("x", "y", "z"))
        out: dict[str, Any] = {
            **self.info,
            "source": self.source,
            "columns": list(self.columns),
            "lock_ranges": [r.to_dict() for r in self.ranges],
            "healthy_in_lock_ranges": self.healthy_in_ranges,
            "angles": self.settings.angles,
            "bisections": self.settings.bisections,
            "angle_resolution": self.angle_resolution(),
            "tolerance": {
                "position": ik.position_tolerance,
                "orientation": ik.orientation_tolerance if angular else None,
            },
            "search": {
                "starts": self.settings.starts,
                "bisection_starts": min(self.settings.starts, BISECTION_STARTS),
                "warm_starts": "the healthy witness (or the map's pose), then the witnesses of "
                "the neighbouring lock angles; seeds: each joint's angle in the target's "
                "witnesses and in the neighbouring targets' healthy witnesses",
                "iterations": ik.iterations,
                "seed": self.settings.seed,
                "ik_runs": self.ik_runs,
                "unreachable_verdicts": self.unreachable_verdicts,
                "verdicts": self.verdict_counts(),
            },
            "witness_check": self.check.to_dict(),
            "constraints": self.constraints,
            "count": len(self.targets),
            "reachable_count": reach,
            "tolerant_count": self.tolerant_count,
            "tolerant_share": self.tolerant_share,
            "strands_most": self.strands_most,
            "joints": [
                {
                    "joint": r.name,
                    "stranded_targets": counts[i],
                    "stranded_share": counts[i] / reach if reach else None,
                    "stranded_angle_share": shares[i],
                }
                for i, r in enumerate(self.ranges)
            ],
            "targets": [
                {
                    "target": list(t.target),
                    "reachable": t.reachable,
                    "tolerant": t.tolerant,
                    "verdict": None if t.verdict is None else self.verdict(t.verdict),
                    "stranded_by": [
                        {
                            "joint": names[j.joint],
                            "intervals": [list(v) for v in j.intervals],
                            "verdicts": [self.verdict(v) for v in j.verdicts],
                        }
                        for j in t.stranded_by
                    ],
                    "witness": None if t.witness is None else t.witness.tolist(),
                }
                for t in self.targets
            ],
        }
        if self.grid is not None:
            g = self.grid
            out["region"] = {
                "lower": list(g.origin),
                "upper": list(g.upper),
                "cell_size": g.size,
                "shape": list(g.shape),
            }
            out["reachable_volume"] = reach * g.cell_measure
            out["tolerant_volume"] = self.tolerant_count * g.cell_measure
        return out


#: Called with the number of targets done after each chunk.
ProgressCallback = Callable[[int], None]


def reach_targets(
    arm: Arm,
    targets: ArrayLike,
    *,
    lock: Mapping[str, tuple[float, float]] | None = None,
    settings: ReachSettings | None = None,
    guesses: ArrayLike | None = None,
    constraints: Constraints | None = None,
    grid: Grid | None = None,
    source: str = "given",
    executor: Executor | None = None,
    progress: ProgressCallback | None = None,
    healthy_in_ranges: bool = False,
) -> ReachResult:
    """Which targets the arm still reaches with any one joint locked at any angle of its range.

    Args:
        arm: The arm; its task says what a target is (:func:`ftarm.arm.ik.goal_columns`).
        targets: Targets ``(T, d)`` in the task's goal columns [m, rad].
        lock: Narrower lock ranges, ``joint name -> (lowest, highest)`` [rad or m]; other
            joints may lock anywhere within their limits.
        settings: The grid of lock angles and the search effort.
        guesses: A first guess of a healthy pose per target ``(T, n)``, NaN rows for none.
        constraints: What a witness satisfies, as for :func:`ftarm.optimize_pose`: clear of
            the arm itself and its cell by the clearance, the free joints within the limit
            margins (``None``: the defaults; :data:`ftarm.cell.constraints.UNCONSTRAINED` for the
            bare joint limits).
        grid: The region's grid when the targets are its cell centres (for volumes).
        source: Where the targets came from, for the report.
        executor: Where the chunks run (:mod:`ftarm.executor`); default this process.
        progress: Called with the number of targets done after each chunk.
        healthy_in_ranges: Count a target reachable only when the healthy arm reaches it with
            every joint inside its lock range (before a failure the arm works inside the
            artificial limits C_A; docs/theory.md §10).

    Returns:
        The :class:`ReachResult`.

    Raises:
        InvalidInputError: for targets of the wrong shape or not finite, a task whose goals
            are not tip positions or poses, or bad settings.
        JointNotFoundError, LockRangeError: for a bad lock range.
        LimitMarginError, CollisionModelError, CellError: for constraints that cannot be used.
    """
    cfg = ReachSettings() if settings is None else settings
    columns = goal_columns(arm.task)
    values = Goals.of(arm.task, np.atleast_2d(np.asarray(targets, dtype=float)))
    ranges = lock_ranges(arm, lock)
    T = len(values)
    guess = np.full((T, arm.n), np.nan) if guesses is None else np.array(guesses, dtype=float)
    if guess.shape != (T, arm.n):
        raise InvalidInputError(f"guesses must have shape ({T}, {arm.n}), got {guess.shape}")
    from ftarm.cell.constraints import portable_constraints

    active = resolve(arm, constraints)
    plan = plan_chunks(T, CHUNK_TARGETS)
    found: list[TargetReach] = []

    def merge(i: int, part: tuple[TargetReach, ...]) -> None:
        found.extend(part)

    run = resolve_executor(executor)
    problem = ReachProblem(
        ship(arm, run.in_process),
        values.values,
        guess,
        ranges,
        cfg,
        portable_constraints(arm, active),
        active.margins,
        healthy_in_ranges,
    )
    if run.in_process:  # the chunks reuse this process's collision model
        _PREPARED.clear()
        _PREPARED[id(problem)] = (problem, arm, active)
    run.run(
        reach_chunk,
        problem,
        list(plan),
        merge,
        describe=lambda c: c.describe("targets"),
        progress=None if progress is None else (lambda i: progress(plan[i].size)),
    )
    done = tuple(found)
    return ReachResult(
        info=arm.info(),
        columns=columns,
        targets=done,
        ranges=ranges,
        settings=cfg,
        check=check_witnesses(arm, done, cfg.ik, active),
        constraints=active.describe(),
        grid=grid,
        source=source,
        healthy_in_ranges=healthy_in_ranges,
    )
