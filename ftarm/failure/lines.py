r"""The lock-angle lines of a reach sweep: every (target, locked joint) pair, searched together.

A *line* is one target with one locked joint. Its reachable lock angles are a union of
intervals; this module finds every interval that a witness touches, and bisects each end to
the final bracket width. A line holds *points*: lock angles with a verdict and, where
reachable, a witness pose. They come from

1. **seeds**: the angle the locked joint has in a witness of the same target (the healthy
   witness, or the witness of another joint locked somewhere). Locking the joint there leaves
   that very pose, which reaches the target: a verdict with no inverse kinematics at all;
2. **the grid**: N angles evenly spaced over the lock range, tried from the healthy witness,
   then by continuation from their reachable neighbours, then from the Sobol starts;
3. **continuation**: every unreachable point next to a reachable one is tried from that
   neighbour's witness (once per pair), until no new point is reached;
4. **bisection**: between neighbouring points whose verdicts differ, the midpoint is tried
   (from the reachable side's witness first), until the bracket is at most the final width;
   then the unreachable end of every bracket is tried from the witness next to it
   (continuation again), and bisection resumes where that reaches it.

After the first pass, each line is tried (warm, from this target's and the neighbour's healthy
witness) at the angle its joint has in the healthy witnesses of the neighbouring targets of
the chunk, where that angle falls in a stranded stretch; then the witnesses found on a
target's other lines seed every line again
(a seed that lies between two unreachable points is a window the grid did not see), and the
continuation and the bisection run again, until a round adds no seed.

Every stage runs one batch over all lines of a chunk.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

#: Rounds of seeding from the witnesses of a target's other lines.
POOL_ROUNDS = 4

#: Angles per line at which a proof of unreachability is looked for before any search.
PROOF_SAMPLES = 1024

#: ``proven(goals, joints, angles) -> (K,) bool``: a proof that each target is out of reach
#: with the joint locked at the angle (no search needed).
Proof = Callable[[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]], NDArray[np.bool_]]

#: Largest number of bisection rounds (a guard; the final width ends them long before).
MAX_BISECTION_ROUNDS = 64

#: Sobol starts at a bisection midpoint that its warm start (the reachable end's witness) did
#: not reach (at most the search's own): the grid angles get all of them.
BISECTION_STARTS = 16


class Solver(Protocol):
    """What the lines need of the search: batched verdicts and the bounds of a witness."""

    bounds: tuple[NDArray[np.float64], NDArray[np.float64]]

    def solve(
        self,
        goal: NDArray[np.int64],
        joint: NDArray[np.int64],
        angle: NDArray[np.float64],
        warm: NDArray[np.float64],
        cold: bool | int,
    ) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        """Verdicts and witnesses of queries; ``warm (Q, W, n)`` holds NaN rows for none;
        ``cold``: whether the Sobol starts follow (``True``: all of them; a number: at most
        that many)."""
        ...


class LockLines:
    """The points of every line of a chunk.

    Args:
        goal: Target index (in the chunk) of each line ``(L,)``.
        joint: Locked joint of each line ``(L,)``.
        lower, upper: Lock range of each line ``(L,)`` [rad or m].
        final: Width of a final bisection bracket of each line ``(L,)`` [rad or m].
        n: Number of joints.
        proven: A proof of unreachability at an angle, or ``None`` (:data:`Proof`).
    """

    def __init__(
        self,
        goal: NDArray[np.int64],
        joint: NDArray[np.int64],
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
        final: NDArray[np.float64],
        n: int,
        proven: Proof | None = None,
    ) -> None:
        self.goal, self.joint = goal, joint
        self.lower, self.upper, self.final = lower, upper, final
        self.line = np.zeros(0, dtype=np.int64)
        self.angle = np.zeros(0)
        self.ok = np.zeros(0, dtype=bool)
        self.wit = np.zeros((0, n))
        self.cert = np.zeros(0, dtype=bool)  # proven unreachable (never searched)
        self.proven = proven
        self.seeds = 0  # seeds added (with no inverse kinematics)
        self.tried: set[tuple[int, int]] = set()  # (point, point whose witness it was tried from)

    @property
    def n(self) -> int:
        return int(self.wit.shape[1])

    def add(
        self,
        line: NDArray[np.int64],
        angle: NDArray[np.float64],
        ok: NDArray[np.bool_],
        wit: NDArray[np.float64],
        cert: NDArray[np.bool_] | None = None,
    ) -> NDArray[np.int64]:
        """Append points (``cert``: proven unreachable); returns their indices."""
        start = len(self.angle)
        proof = np.zeros(len(angle), bool) if cert is None else cert
        self.cert = np.concatenate((self.cert, proof.astype(bool)))
        self.line = np.concatenate((self.line, line.astype(np.int64)))
        self.angle = np.concatenate((self.angle, angle.astype(float)))
        self.ok = np.concatenate((self.ok, ok.astype(bool)))
        self.wit = np.concatenate((self.wit, wit.reshape(-1, self.n)))
        return np.arange(start, len(self.angle), dtype=np.int64)

    def add_grid(self, grids: list[NDArray[np.float64]]) -> None:
        """The grid angles of every line (``grids[l]``), not tried yet."""
        if not grids:  # a chunk whose targets the healthy arm reaches none of: no lines
            return
        line = np.concatenate([np.full(len(g), i, dtype=np.int64) for i, g in enumerate(grids)])
        angle = np.concatenate(grids)
        cert = self._proof(line, angle)
        self.add(
            line, angle, np.zeros(len(angle), bool), np.full((len(angle), self.n), np.nan), cert
        )

    def _proof(self, line: NDArray[np.int64], angle: NDArray[np.float64]) -> NDArray[np.bool_]:
        if self.proven is None or line.size == 0:
            return np.zeros(len(angle), dtype=bool)
        return np.asarray(self.proven(self.goal[line], self.joint[line], angle), dtype=bool)

    def add_proven_windows(self) -> None:
        """For every line, the angle that the proof finds deepest out of reach in each run of
        proven angles of a dense sample: stranding windows narrower than the grid step."""
        if self.proven is None:
            return
        t = np.linspace(0.0, 1.0, PROOF_SAMPLES)
        L = len(self.goal)
        line = np.repeat(np.arange(L, dtype=np.int64), PROOF_SAMPLES)
        angle = (self.lower[:, None] + (self.upper - self.lower)[:, None] * t).ravel()
        proof = self._proof(line, angle).reshape(L, PROOF_SAMPLES)
        picks = []
        for k in np.flatnonzero(proof.any(axis=1)).tolist():
            edges = np.flatnonzero(np.diff(np.concatenate(([0], proof[k].astype(int), [0]))))
            for a, b in zip(edges[::2], edges[1::2], strict=True):
                picks.append(k * PROOF_SAMPLES + (a + b - 1) // 2)
        if picks:
            idx = np.array(picks, dtype=np.int64)
            count = idx.size
            self.add(
                line[idx],
                angle[idx],
                np.zeros(count, bool),
                np.full((count, self.n), np.nan),
                np.ones(count, bool),
            )

    def order(self) -> NDArray[np.int64]:
        """Points sorted by line, then angle, a reachable point before an unreachable one at the
        same angle."""
        return np.lexsort((~self.ok, self.angle, self.line))

    def by_line(self) -> list[NDArray[np.int64]]:
        """Each line's points, in :meth:`order`."""
        o = self.order()
        cuts = np.searchsorted(self.line[o], np.arange(len(self.goal) + 1))
        return [o[a:b] for a, b in itertools.pairwise(cuts)]

    def pairs(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Neighbouring points of the same line, ``(left, right)`` indices."""
        o = self.order()
        same = self.line[o[:-1]] == self.line[o[1:]]
        return o[:-1][same], o[1:][same]

    # -- the stages ---------------------------------------------------------------------------

    def search(self, solver: Solver, healthy: NDArray[np.float64]) -> None:
        """Seeds, grid, continuation, Sobol starts, bisection, then rounds of seeding."""
        self.seed(healthy[self.goal], np.arange(len(self.goal)))
        self.add_proven_windows()
        grid = np.flatnonzero(~self.ok & ~self.cert)
        line = self.line[grid]
        s, w = solver.solve(
            self.goal[line],
            self.joint[line],
            self.angle[grid],
            healthy[self.goal[line]][:, None, :],
            False,
        )
        self._settle(grid, s, w)
        self.continue_(solver)
        todo = grid[~self.ok[grid]]
        if todo.size:
            line = self.line[todo]
            s, w = solver.solve(
                self.goal[line],
                self.joint[line],
                self.angle[todo],
                np.empty((todo.size, 0, self.n)),
                True,
            )
            self._settle(todo, s, w)
            self.continue_(solver)
        self.refine(solver)
        if self.seed_from_neighbours(solver, healthy):
            self.continue_(solver)
            self.refine(solver)
        for _ in range(POOL_ROUNDS):
            if not self.seed_from_pool(solver.bounds):
                break
            self.continue_(solver)
            self.refine(solver)

    def _settle(
        self, points: NDArray[np.int64], s: NDArray[np.bool_], w: NDArray[np.float64]
    ) -> None:
        self.ok[points[s]] = True
        self.wit[points[s]] = w[s]

    def seed(self, poses: NDArray[np.float64], lines: NDArray[np.int64]) -> int:
        """Points at the locked joint's angle in ``poses`` (one per entry of ``lines``), for
        those within the line's lock range; returns how many were added."""
        a = poses[np.arange(len(lines)), self.joint[lines]]
        inside = (a >= self.lower[lines]) & (a <= self.upper[lines])
        if not inside.any():
            return 0
        self.add(lines[inside], a[inside], np.ones(int(inside.sum()), bool), poses[inside])
        self.seeds += int(inside.sum())
        return int(inside.sum())

    def refine(self, solver: Solver) -> None:
        """Bisect, then continue from the new witnesses (an end found by bisection is tried
        from the witness next to it), and again while continuation reaches new points."""
        for _ in range(MAX_BISECTION_ROUNDS):
            self.bisect(solver)
            if not self.continue_(solver):
                return

    def continue_(self, solver: Solver) -> int:
        """Try every unreachable point from its reachable neighbours' witnesses (once per
        pair), until none is new; returns how many points it reached."""
        reached = 0
        while True:
            left, right = self.pairs()
            fwd = self.ok[left] & ~self.ok[right]  # right tried from left
            back = ~self.ok[left] & self.ok[right]
            todo = np.concatenate((right[fwd], left[back]))
            src = np.concatenate((left[fwd], right[back]))
            fresh = np.array(
                [
                    (int(a), int(b)) not in self.tried and not self.cert[a]
                    for a, b in zip(todo, src, strict=True)
                ],
                dtype=bool,
            )
            todo, src = todo[fresh], src[fresh]
            if todo.size == 0:
                return reached
            self.tried.update(zip(todo.tolist(), src.tolist(), strict=True))
            points, slot = np.unique(todo, return_inverse=True)
            warm = np.full((points.size, 2, self.n), np.nan)
            first = np.ones(todo.size, dtype=bool)
            seen: set[int] = set()
            for k, p in enumerate(slot.tolist()):
                first[k] = p not in seen
                seen.add(p)
            warm[slot[first], 0] = self.wit[src[first]]
            warm[slot[~first], 1] = self.wit[src[~first]]
            line = self.line[points]
            s, w = solver.solve(self.goal[line], self.joint[line], self.angle[points], warm, False)
            if not s.any():
                return reached
            self._settle(points, s, w)
            reached += int(s.sum())

    def brackets(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Neighbouring points whose verdicts differ and that are wider than the final width:
        ``(reachable, unreachable)`` indices."""
        left, right = self.pairs()
        differ = self.ok[left] != self.ok[right]
        wide = self.angle[right] - self.angle[left] > self.final[self.line[left]] * (1 + 1e-9)
        left, right = left[differ & wide], right[differ & wide]
        good = np.where(self.ok[left], left, right)
        bad = np.where(self.ok[left], right, left)
        return good, bad

    def bisect(self, solver: Solver) -> None:
        """Bisect every bracket until it is at most the final width, all brackets at once."""
        for _ in range(MAX_BISECTION_ROUNDS):
            good, bad = self.brackets()
            if good.size == 0:
                return
            mid = 0.5 * (self.angle[good] + self.angle[bad])
            line = self.line[good]
            cert = self._proof(line, mid)
            s = np.zeros(mid.size, dtype=bool)
            w = np.full((mid.size, self.n), np.nan)
            go = np.flatnonzero(~cert)
            s[go], w[go] = solver.solve(
                self.goal[line[go]],
                self.joint[line[go]],
                mid[go],
                self.wit[good[go]][:, None, :],
                BISECTION_STARTS,
            )
            new = self.add(line, mid, s, w, cert)
            self.tried.update(zip(new.tolist(), good.tolist(), strict=True))

    def seed_from_pool(self, bounds: tuple[NDArray[np.float64], NDArray[np.float64]]) -> int:
        """Seed every line with the witnesses of its target's other lines that lie within the
        bounds and between two unreachable points of the line (one seed per gap); returns how
        many were added."""
        lower, upper = bounds
        reach = np.flatnonzero(self.ok)
        reach = reach[np.argsort(self.goal[self.line[reach]], kind="stable")]
        reach_goal = self.goal[self.line[reach]]
        split = self.by_line()
        lines, poses = [], []
        for line in range(len(self.goal)):
            g = self.goal[line]
            pool = reach[np.searchsorted(reach_goal, g) : np.searchsorted(reach_goal, g, "right")]
            pool = pool[self.line[pool] != line]
            if pool.size == 0:
                continue
            W = self.wit[pool]
            f = int(self.joint[line])
            free = np.ones(self.n, dtype=bool)
            free[f] = False
            within = np.all((W[:, free] >= lower[free]) & (W[:, free] <= upper[free]), axis=1)
            a = W[:, f]
            inside = within & (a >= self.lower[line]) & (a <= self.upper[line])
            mine = split[line]
            pick = _in_gaps(self.angle[mine], self.ok[mine], a, inside)
            lines.extend([line] * len(pick))
            poses.extend(W[pick])
        if not lines:
            return 0
        return self.seed(np.array(poses), np.array(lines, dtype=np.int64))

    def seed_from_neighbours(self, solver: Solver, healthy: NDArray[np.float64]) -> int:
        """Try every line at the angle its joint has in the healthy witnesses of the
        neighbouring targets of the chunk (the one before and after), where that angle falls
        between two unreachable points: from this target's healthy witness and from the
        neighbour's. Only the angles reached are kept (as points); returns how many."""
        targets = np.unique(self.goal)
        rank = {int(g): i for i, g in enumerate(targets.tolist())}
        split = self.by_line()
        lines, angles, warm = [], [], []
        for line in range(len(self.goal)):
            g, f = int(self.goal[line]), int(self.joint[line])
            mine = split[line]
            for k in (rank[g] - 1, rank[g] + 1):
                if not 0 <= k < targets.size:
                    continue
                nb = healthy[targets[k]]
                a = np.array([nb[f]])
                inside = (a >= self.lower[line]) & (a <= self.upper[line])
                if _in_gaps(self.angle[mine], self.ok[mine], a, inside):
                    lines.append(line)
                    angles.append(a[0])
                    warm.append([healthy[g], nb])
        if not lines:
            return 0
        which = np.array(lines, dtype=np.int64)
        at = np.array(angles)
        s, w = solver.solve(self.goal[which], self.joint[which], at, np.array(warm), False)
        if s.any():
            self.add(which[s], at[s], s[s], w[s])
        return int(s.sum())

    def points_of(
        self, line: int, split: list[NDArray[np.int64]] | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64]]:
        """One line's angles (sorted, each once: a reachable verdict wins), verdicts and
        witnesses (NaN rows where unreachable); ``split``: :meth:`by_line`, computed once."""
        o = (self.by_line() if split is None else split)[line]
        angles, first = np.unique(self.angle[o], return_index=True)
        keep = o[first]
        return angles, self.ok[keep], self.wit[keep]


def _in_gaps(
    angles: NDArray[np.float64],
    ok: NDArray[np.bool_],
    candidates: NDArray[np.float64],
    usable: NDArray[np.bool_],
) -> list[int]:
    """Indices of the candidates that fall where neither neighbouring point is reachable
    (the first usable one per gap)."""
    pos = np.searchsorted(angles, candidates, side="left")
    S = len(angles)
    picked: list[int] = []
    gaps: set[int] = set()
    for k in np.flatnonzero(usable).tolist():
        p = int(pos[k])
        left_ok = p > 0 and bool(ok[p - 1])
        right_ok = p < S and bool(ok[p])
        if left_ok or right_ok or p in gaps:
            continue
        gaps.add(p)
        picked.append(k)
    return picked
