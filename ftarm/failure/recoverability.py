r"""A motion planned for recoverability: the self-motion that keeps most failures recoverable.

Whether the arm recovers from joint f locking at time t depends only on its pose at t: the
other joints start there and follow the rest of the path (:func:`ftarm.failure.plan.recover`).
A redundant arm chooses that pose along its self-motion. The planner of ``ftarm plan
--recoverability`` chooses it at the failure times of the grid
(:func:`ftarm.failure.plan.failure_waypoints`), in four steps:

1. **Lanes.** From the start pose it walks along the self-motion (the null space of J, each
   step put back on the path's first waypoint by inverse kinematics), both ways along every
   null-space direction, one pose every ``lane_spacing`` rad, at most ``lanes`` poses in all.
   Each pose starts a lane: the minimum-norm motion from it. The minimum-norm motion itself
   (the lane of the start pose) and the planned motion are lanes too. A lane may not be used
   where its tip leaves the path, nor across a joint step above :data:`JUMP` times the two
   motions' largest.
2. **Scores.** For each lane at each failure time that a motion from the start can reach (step
   3's rule) and from which it can go on to the end: for every joint, locked at its angle
   there, whether the other joints finish the path within the recovery tolerances. A recovery
   stops as soon as its tip leaves them (``recover(..., give_up=True)``).
3. **A path through the scores.** Dynamic programming over the failure times: between two
   failure times ``m`` waypoints apart the motion stays on its lane or moves to a lane at most
   ``m * step`` rad away (``step`` as the planned motion's largest self-motion per waypoint),
   blending from one lane into the other over the interval, each blended pose put back on its
   waypoint by inverse kinematics (a blend whose joint step exceeds the lanes' bound plus
   ``step`` is not used). It maximises the number of recoverable (joint, time) pairs,
   then the least switching. Staying on the minimum-norm lane is one such path, so the motion
   recovers from at least as many failures on the grid as the minimum-norm motion (and the
   planned one).
4. **Clearance, checked lazily** (with collisions on): the recoveries and poses of the chosen
   motion are checked; what fails is dropped and step 3 runs again, until the chosen motion
   passes. Where no motion through the lanes stays clear itself, the poses' clearance is left
   out of the choice (the recoveries' is not), as the other two motions are not held to it.

The scores are exact for the failure times of the grid; between them the motion is not
scored. The lanes cover the self-motion the walk finds from the start: another branch of the
inverse kinematics, or a part of the self-motion cut off by the limits, is not seen.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.arm import Arm
from ftarm.arm.ik import Goals, solve_ik, tip_errors
from ftarm.cell.constraints import ActiveConstraints
from ftarm.failure.plan import PlanSettings, TipPath, failure_waypoints, recover
from ftarm.measures.locked import fault_tolerance

#: Share of the lane spacing a walk step must move, below which the walk is stuck (at a limit).
STUCK = 0.25

#: A lane's joint step between waypoints (the norm) may be at most this many times the largest
#: of the minimum-norm and the planned motion's; a larger one is a jump, not a motion.
JUMP = 1.5


@dataclass(frozen=True)
class RecoverabilityPlan:
    """The motion of the recoverability planner and what its search saw.

    Attributes:
        q: The motion ``(N, n)`` [rad or m].
        lanes: Lanes searched (the walk's poses, the minimum-norm and the planned motion).
        scored: (lane, failure time) pairs scored.
        recoverable: Recoverable (joint, failure time) pairs the search found for the motion.
        switches: Failure-time intervals over which the motion moves to another lane.
        rounds: Times the path was chosen (more than one when clearance checks dropped some).
        seconds: Wall time of the search [s].
    """

    q: NDArray[np.float64] = field(repr=False)
    lanes: int
    scored: int
    recoverable: int
    switches: int
    rounds: int
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        """JSON form: every attribute but ``q``."""
        return {
            "lanes": self.lanes,
            "scored": self.scored,
            "recoverable": self.recoverable,
            "switches": self.switches,
            "rounds": self.rounds,
            "seconds": self.seconds,
        }


# --------------------------------------------------------------------------------------------
# Lanes
# --------------------------------------------------------------------------------------------


def _null_basis(arm: Arm, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """An orthonormal basis ``(n, n - m)`` of the null space of the task Jacobian at ``q``."""
    J = arm.jacobian(q)
    _, _, Vt = np.linalg.svd(J)
    return np.asarray(Vt[J.shape[0] :].T)


def self_motion_poses(
    arm: Arm,
    goal: Goals,
    q: NDArray[np.float64],
    *,
    spacing: float,
    count: int,
    settings: PlanSettings,
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]],
) -> NDArray[np.float64]:
    """Poses along the self-motion through ``q`` that keep the tip on ``goal``.

    Walks both ways along every direction of the null space at ``q``, each step ``spacing``
    long along the null space (its direction carried over from the last step), then put back
    on the goal by inverse kinematics. A walk ends after ``count / (2 d)`` poses (d the
    null space's dimension), where the inverse kinematics fails, where it is stuck at the
    bounds, or where it comes back to ``q``.

    Args:
        arm: The arm.
        goal: The one goal, in the arm's task.
        q: The pose the walks start from (on the goal) [rad or m].
        spacing: Length of a step [rad or m].
        count: Most poses in all.
        settings: The plan's settings (its inverse-kinematics settings are used).
        bounds: ``(lower, upper)`` the poses stay within [rad or m].

    Returns:
        The poses ``(K, n)``, without ``q``.
    """
    basis = _null_basis(arm, q)
    d = basis.shape[1]
    per_walk = count // (2 * d) if d else 0
    if per_walk == 0:
        return np.empty((0, arm.n))
    direction = np.hstack([basis, -basis]).T  # (2d, n)
    current = np.repeat(q[None], 2 * d, axis=0)
    walking = np.ones(2 * d, dtype=bool)
    out = []
    for step in range(per_walk):
        live = np.flatnonzero(walking)
        if live.size == 0:
            break
        for w in live:
            B = _null_basis(arm, current[w])
            v = B @ (B.T @ direction[w])
            norm = float(np.linalg.norm(v))
            direction[w] = v / norm if norm > 1e-12 else 0.0
        starts = np.clip(current[live] + spacing * direction[live], bounds[0], bounds[1])
        sol = solve_ik(
            arm,
            goal.take(np.zeros(live.size, np.int64)),
            starts,
            settings=settings.ik,
            bounds=bounds,
        )
        moved = np.linalg.norm(sol.q - current[live], axis=1)
        home = np.linalg.norm(sol.q - q, axis=1) < 0.5 * spacing
        ok = sol.solved & (moved > STUCK * spacing) & ~(home & (step > 0))
        walking[live[~ok]] = False
        current[live[ok]] = sol.q[ok]
        out.extend(sol.q[ok])
    return np.array(out).reshape(-1, arm.n)


def follow_lanes(
    arm: Arm,
    path: TipPath,
    starts: NDArray[np.float64],
    settings: PlanSettings,
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]],
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The minimum-norm motion from each start ``(L, n)`` along the path.

    Returns:
        ``(q, solved)``: the lanes ``(L, N, n)`` [rad or m], and whether each lane's tip is on
        the path at each waypoint and every one before ``(L, N)``.
    """
    L, N = len(starts), len(path.time)
    Q = np.empty((L, N, arm.n))
    Q[:, 0] = starts
    solved = np.ones((L, N), dtype=bool)
    for k in range(1, N):
        sol = solve_ik(
            arm, path.goals.take(np.full(L, k)), Q[:, k - 1], settings=settings.ik, bounds=bounds
        )
        Q[:, k] = sol.q
        solved[:, k] = sol.solved
    return Q, np.logical_and.accumulate(solved, axis=1)


# --------------------------------------------------------------------------------------------
# The search
# --------------------------------------------------------------------------------------------


class _Search:
    """The lanes, their scores and the path through them (steps 2 to 4 of the module)."""

    def __init__(
        self,
        arm: Arm,
        path: TipPath,
        lanes: NDArray[np.float64],
        alive: NDArray[np.bool_],
        settings: PlanSettings,
        active: ActiveConstraints,
        limit: float,
        clear_poses: bool = True,
    ) -> None:
        self.arm, self.path, self.lanes, self.settings, self.active = (
            arm,
            path,
            lanes,
            settings,
            active,
        )
        self.limit = limit
        self.clear_poses = clear_poses and active.clearance is not None
        self.alive = alive.copy()
        N = len(path.time)
        self.index = failure_waypoints(N, settings.failure_times)
        self.ends = np.append(self.index[1:], N - 1)  # each stage's interval runs to here
        L, G = len(lanes), len(self.index)
        self.ok = np.zeros((L, G, arm.n), dtype=bool)
        self.checked = np.zeros((L, G, arm.n), dtype=bool)
        self.scored = np.zeros((L, G), dtype=bool)
        self.pose_checked = np.zeros(alive.shape, dtype=bool)
        self.forbidden: set[tuple[int, int, int]] = set()
        self.recoveries: dict[tuple[int, int, int], NDArray[np.float64]] = {}
        at = lanes[:, self.index].reshape(-1, arm.n)
        ft = fault_tolerance(arm.jacobians(at), method="direct")
        self.worst = np.asarray(ft.worst_case, dtype=float).reshape(L, G)

    # The rule of step 3 -------------------------------------------------------------------

    def _runs(self) -> NDArray[np.bool_]:
        """Whether each lane is alive over each stage's interval ``(L, G)``."""
        return np.array(
            [
                self.alive[:, k0 : k1 + 1].all(axis=1)
                for k0, k1 in zip(self.index, self.ends, strict=True)
            ]
        ).T

    def _moves(self, g: int, runs: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """Allowed moves ``(L, L)`` from lane i at failure time g - 1 to lane j at g."""
        k0, k1 = int(self.index[g - 1]), int(self.index[g])
        at = self.lanes[:, k1]
        dist = np.linalg.norm(at[:, None] - at[None, :], axis=-1)
        both = runs[:, g - 1][:, None] & runs[:, g - 1][None, :] & runs[:, g][None, :]
        allowed = both & (dist <= (k1 - k0) * self.settings.step)
        for gg, i, j in self.forbidden:
            if gg == g:
                allowed[i, j] = False
        return np.asarray(allowed)

    def candidates(self, start: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """(lane, failure time) pairs on some path from the start lanes to the end ``(L, G)``."""
        runs = self._runs()
        G = len(self.index)
        moves = [self._moves(g, runs) if g else None for g in range(G)]
        ahead = np.zeros(runs.shape, dtype=bool)
        ahead[:, 0] = start & runs[:, 0]
        for g in range(1, G):
            ahead[:, g] = (ahead[:, g - 1][:, None] & moves[g]).any(axis=0)
        behind = np.zeros(runs.shape, dtype=bool)
        behind[:, G - 1] = runs[:, G - 1]
        for g in range(G - 2, -1, -1):
            behind[:, g] = (moves[g + 1] & behind[:, g + 1][None, :]).any(axis=1)
        return ahead & behind

    # Step 2 -------------------------------------------------------------------------------

    def score(self, pairs: NDArray[np.bool_]) -> None:
        """Score the (lane, failure time) pairs not scored yet (inverse kinematics only)."""
        todo = np.argwhere(pairs & ~self.scored)
        if todo.size == 0:
            return
        n = self.arm.n
        lane = np.repeat(todo[:, 0], n)
        stage = np.repeat(todo[:, 1], n)
        joints = np.tile(np.arange(n), len(todo))
        at = self.index[stage]
        bounds = (self.active.lower, self.active.upper)
        motions = recover(
            self.arm,
            self.path,
            self.lanes[lane],
            joints,
            at,
            settings=self.settings,
            bounds=bounds,
            give_up=True,
        )
        N = len(self.path.time)
        for p in range(len(joints)):
            k = int(at[p])
            rest = motions[p, k + 1 :]
            _, ep, eo = tip_errors(self.arm, self.path.goals.take(np.arange(k + 1, N)), rest)
            ok = float(ep.max()) <= self.settings.recovery_tolerance and (
                float(eo.max()) <= self.settings.recovery_orientation_tolerance
            )
            i, g, f = int(lane[p]), int(stage[p]), int(joints[p])
            self.ok[i, g, f] = ok
            if ok and self.active.clearance is not None:
                self.recoveries[(i, g, f)] = rest
        self.scored[todo[:, 0], todo[:, 1]] = True
        if self.active.clearance is None:
            self.checked[todo[:, 0], todo[:, 1]] = True

    # Step 3 -------------------------------------------------------------------------------

    def best_path(self, start: NDArray[np.bool_]) -> list[int] | None:
        """The lane at each failure time of the path with the most recoverable pairs (then
        the least switching), or ``None`` when no lane runs from the start to the end."""
        runs = self._runs()
        G = len(self.index)
        L = len(self.lanes)
        # Ties (the same count) go to pairs whose clearance is checked (fewer rounds), to a
        # higher worst case and to the least switching: each bonus sums to below a quarter
        # of one pair.
        bonus = 0.25 / (1.0 + self.ok.size)
        counts = self.ok.sum(axis=2) + bonus * (self.ok & self.checked).sum(axis=2)
        counts = counts + 0.25 * self.worst / (1.0 + G * max(float(self.worst.max()), 1e-300))
        counts = np.where(self.scored, counts, 0.0)
        eps = 0.25 / (1.0 + len(self.path.time) * self.settings.step)
        value = np.full((L, G), -np.inf)
        back = np.zeros((L, G), dtype=np.int64)
        value[:, 0] = np.where(start & runs[:, 0] & self.scored[:, 0], counts[:, 0], -np.inf)
        for g in range(1, G):
            k1 = int(self.index[g])
            at = self.lanes[:, k1]
            dist = np.linalg.norm(at[:, None] - at[None, :], axis=-1)
            cand = np.where(self._moves(g, runs), value[:, g - 1][:, None] - eps * dist, -np.inf)
            back[:, g] = np.argmax(cand, axis=0)
            best = cand[back[:, g], np.arange(L)]
            value[:, g] = np.where(self.scored[:, g], best + counts[:, g], -np.inf)
        last = np.where(runs[:, G - 1], value[:, G - 1], -np.inf)
        j = int(np.argmax(last))
        if not np.isfinite(last[j]):
            return None
        seq = [j]
        for g in range(G - 1, 0, -1):
            seq.append(int(back[seq[-1], g]))
        return seq[::-1]

    def motion(self, seq: Sequence[int]) -> tuple[NDArray[np.float64], list[tuple[int, int, int]]]:
        """The motion along the lanes ``seq`` (one per failure time), blended between lanes,
        and the moves whose blend failed (stage, from, to)."""
        Q = self.lanes[seq[0]].copy()  # to the first failure time, the start (waypoint 0)
        failed = []
        bounds = (self.active.lower, self.active.upper)
        for g in range(1, len(self.index)):
            i, j = seq[g - 1], seq[g]
            k0, k1 = int(self.index[g - 1]), int(self.index[g])
            Q[k0 + 1 : k1 + 1] = self.lanes[j, k0 + 1 : k1 + 1]
            if i == j or k1 - k0 < 2:
                continue
            ks = np.arange(k0 + 1, k1)
            alpha = ((ks - k0) / (k1 - k0))[:, None]
            starts = (1 - alpha) * self.lanes[i, ks] + alpha * self.lanes[j, ks]
            starts = np.clip(starts, bounds[0], bounds[1])
            sol = solve_ik(
                self.arm, self.path.goals.take(ks), starts, settings=self.settings.ik, bounds=bounds
            )
            Q[ks] = sol.q
            steps = np.linalg.norm(np.diff(Q[k0 : k1 + 1], axis=0), axis=1)
            ok = sol.solved
            if self.clear_poses:
                ok = ok & np.array([self.active.passes(q) for q in sol.q])
            if not ok.all() or steps.max() > self.limit + self.settings.step:
                failed.append((g, i, j))
        Q[int(self.index[-1]) + 1 :] = self.lanes[seq[-1], int(self.index[-1]) + 1 :]
        return Q, failed

    # Step 4 -------------------------------------------------------------------------------

    def verify(self, seq: Sequence[int]) -> bool:
        """Check the clearance of the lanes' poses and recoveries along ``seq``; whether all
        passed (what fails is dropped)."""
        if self.active.clearance is None:
            return True
        passed = True
        for g, i in enumerate(seq):
            k0, k1 = int(self.index[g]), int(self.ends[g])
            for k in range(k0, k1 + 1 if self.clear_poses else k0):
                if not self.pose_checked[i, k]:
                    self.pose_checked[i, k] = True
                    if not self.active.passes(self.lanes[i, k]):
                        self.alive[i, k] = False
                        passed = False
            for f in np.flatnonzero(self.ok[i, g] & ~self.checked[i, g]):
                self.checked[i, g, f] = True
                rest = self.recoveries.pop((i, g, int(f)))
                if not all(self.active.passes(q) for q in rest):
                    self.ok[i, g, f] = False
                    passed = False
        return passed


def plan_recoverability(
    arm: Arm,
    path: TipPath,
    q_start: NDArray[np.float64],
    *,
    settings: PlanSettings,
    active: ActiveConstraints,
    motions: Sequence[NDArray[np.float64]] = (),
) -> RecoverabilityPlan:
    """The motion along ``path`` from ``q_start`` that the most (joint, failure time) pairs of
    the grid recover from (the module's four steps).

    Args:
        arm: The arm.
        path: The path.
        q_start: The start pose, its tip on the path's first waypoint [rad or m].
        settings: The plan's settings: ``step``, ``lanes``, ``lane_spacing``, the failure
            times and the recovery tolerances.
        active: The bounds the motion keeps and, with collisions, its clearance.
        motions: Motions from ``q_start`` to take as lanes too ``(N, n)`` each (the planned
            motion); the minimum-norm motion always is one.

    Returns:
        The :class:`RecoverabilityPlan`. Where no motion through the lanes stays clear (the
        minimum-norm one may not), the best one is chosen without the clearance of its own
        poses (its recoveries' clearance still counts).
    """
    began = time.perf_counter()
    bounds = (active.lower, active.upper)
    seeds = self_motion_poses(
        arm,
        path.goals.take([0]),
        q_start,
        spacing=settings.lane_spacing,
        count=settings.lanes,
        settings=settings,
        bounds=bounds,
    )
    lanes, alive, limit = _lanes(arm, path, q_start, seeds, motions, settings, bounds)
    start = np.all(lanes[:, 0] == q_start, axis=1)
    search = _Search(arm, path, lanes, alive, settings, active, limit)
    seq, rounds, Q = None, 0, lanes[0].copy()
    if active.passes(q_start):  # else no motion from it is clear
        seq, rounds, Q = _choose(search, start)
    if seq is None:  # no motion runs clear: the best one, its poses' clearance aside
        search = _Search(arm, path, lanes, alive, settings, active, limit, clear_poses=False)
        seq, more, Q = _choose(search, start)
        rounds += more
    if seq is None:
        seq, Q = [0] * len(search.index), lanes[0].copy()
    found = int(sum(search.ok[i, g].sum() for g, i in enumerate(seq)))
    return RecoverabilityPlan(
        q=Q,
        lanes=len(lanes),
        scored=int(search.scored.sum()),
        recoverable=found,
        switches=int(sum(a != b for a, b in pairwise(seq))),
        rounds=rounds,
        seconds=time.perf_counter() - began,
    )


def _lanes(
    arm: Arm,
    path: TipPath,
    q_start: NDArray[np.float64],
    seeds: NDArray[np.float64],
    motions: Sequence[NDArray[np.float64]],
    settings: PlanSettings,
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]],
) -> tuple[NDArray[np.float64], NDArray[np.bool_], float]:
    """The lanes ``(L, N, n)`` (the minimum-norm one first, the given motions last), where
    each is on the path and moves without a jump ``(L, N)``, and the largest joint step."""
    lanes, alive = follow_lanes(arm, path, np.vstack([q_start[None], seeds]), settings, bounds)
    given = [0]
    if motions:
        extra = np.array(motions, dtype=float)
        ik = settings.ik
        ok = []
        for Q in extra:
            _, ep, eo = tip_errors(arm, path.goals, Q)
            on = (ep <= ik.position_tolerance) & (eo <= ik.orientation_tolerance)
            ok.append(np.logical_and.accumulate(on))
        given += list(range(len(lanes), len(lanes) + len(extra)))
        lanes = np.vstack([lanes, extra])
        alive = np.vstack([alive, np.array(ok)])
    steps = np.linalg.norm(np.diff(lanes, axis=1), axis=2)
    limit = JUMP * float(steps[given].max())
    alive[:, 1:] &= steps <= limit
    return lanes, alive, limit


def _choose(
    search: _Search, start: NDArray[np.bool_]
) -> tuple[list[int] | None, int, NDArray[np.float64]]:
    """Steps 2 to 4 until the chosen motion passes its checks: (lanes, rounds, motion)."""
    rounds = 0
    Q = search.lanes[0].copy()
    while True:
        rounds += 1
        search.score(search.candidates(start))
        seq = search.best_path(start)
        if seq is None:
            return None, rounds, Q
        passed = search.verify(seq)
        Q, failed = search.motion(seq)
        search.forbidden.update(failed)
        if passed and not failed:
            return seq, rounds, Q
