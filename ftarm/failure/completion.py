"""The probability of finishing a task when each joint may fail (docs/theory.md §10).

Joint i fails during the task with probability ``p_i``, independently of the others, and locks at
an angle uniform over its artificial range. With at most one failure survivable,
``P(complete | t) = Π_j (1 - p_j) + Σ_i p_i Π_{j≠i} (1 - p_j) s_i(t)`` for a target reachable
before the failure (0 otherwise), where ``s_i(t)`` is the share of joint i's range at which a lock
still reaches t.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.exceptions import InvalidInputError


def check_probabilities(
    probabilities: Mapping[str, float],
    joints: Sequence[str],
    *,
    failures: int = 1,
    two_failures: bool = True,
) -> tuple[float, ...]:
    """The failure probability of each of ``joints`` (0 for a joint not named).

    ``two_failures``: whether the caller can count two failures (its message then names
    ``failures`` 2 as a way out).

    Raises:
        InvalidInputError: for an unknown joint, a probability outside [0, 1], or probabilities
            that sum past 1 when at most one failure is survivable (``failures == 1``: the
            single-failure model then claims more than certainty).
    """
    if failures not in (1, 2):
        raise InvalidInputError(f"`failures` must be 1 or 2, got {failures}", parameter="failures")
    for name, p in probabilities.items():
        if name not in joints:
            raise InvalidInputError(
                f"`failure_probability` names {name!r}, not a joint of the arm; valid: "
                f"{', '.join(joints)}",
                parameter="failure_probability",
            )
        if not (isinstance(p, (int, float)) and math.isfinite(p) and 0.0 <= p <= 1.0):
            raise InvalidInputError(
                f"`failure_probability` of {name} must be in [0, 1], got {p}",
                parameter="failure_probability",
            )
    total = sum(probabilities.values())
    if failures == 1 and total > 1.0 + 1e-12:
        raise InvalidInputError(
            f"`failure_probability` values sum to {total:g} > 1 with at most one failure; give "
            + (
                "smaller probabilities or `failures` 2" if two_failures else "smaller probabilities"
            ),
            parameter="failure_probability",
        )
    return tuple(float(probabilities.get(name, 0.0)) for name in joints)


def completion_probability(
    healthy: ArrayLike, shares: ArrayLike, probabilities: Sequence[float]
) -> NDArray[np.float64]:
    """``P(complete | t)`` per target (docs/theory.md §10).

    Two failures at once leave a planar 3R arm one joint for a two-row task: a set of targets of
    area 0, so only single failures add to the sum.

    Args:
        healthy: ``(N,)``: the target is reachable inside the artificial box.
        shares: ``(N, n)``: the share of each joint's range at which a lock still reaches it.
        probabilities: ``(n,)`` failure probabilities during the task, each in [0, 1].

    Returns:
        ``(N,)`` probabilities in [0, 1].
    """
    p = np.asarray(probabilities, dtype=float)
    s = np.asarray(shares, dtype=float)
    survive = 1.0 - p
    none = float(np.prod(survive))
    only = np.array(
        [p[i] * np.prod(np.delete(survive, i)) for i in range(len(p))], dtype=float
    )  # P(only joint i fails)
    return np.where(np.asarray(healthy, dtype=bool), none + s @ only, 0.0)


def reach_shares(result: Any) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """The healthy verdicts ``(N,)`` and shares ``(N, n)`` of a
    :class:`~ftarm.failure.reach.ReachResult`: one minus the stranding intervals' width over
    the lock range's (a zero-width range: 1 when nothing strands the target, else 0). The
    healthy arm of ``reach`` uses the full limits, not the lock ranges."""
    widths = np.array([r.upper - r.lower for r in result.ranges], dtype=float)
    healthy = np.array([t.reachable for t in result.targets], dtype=bool)
    shares = np.zeros((len(result.targets), len(widths)))
    for i, t in enumerate(result.targets):
        for j in t.joints:
            if widths[j.joint] > 0:
                shares[i, j.joint] = 1.0 - min(j.stranded_length / widths[j.joint], 1.0)
            else:
                shares[i, j.joint] = 0.0 if j.intervals else 1.0
    return healthy, shares


@dataclass(frozen=True)
class ReachCompletion:
    """``P(complete | t)`` of each target of a ``reach`` sweep (docs/theory.md §10).

    The share of joint i is the measure of its lock range whose verdict is reachable over the
    range's width, so a stranding interval found by the search (a ``search`` verdict: no start
    reached the target there) lowers it: where a search verdict counts, the value is a lower
    bound. Each interval's ends are known to the sweep's angle resolution.

    Attributes:
        values: ``(N,)`` probabilities in [0, 1] (0 for a target not reachable when healthy).
        failure_probability: Each joint's probability of failing ``(n,)``.
        search_targets: Targets whose value counts a search verdict: an unreachable target
            of verdict ``search``, or a stranding interval of verdict ``search`` on a joint that
            may fail.
        resolution: The largest change of a value if every interval's ends moved by the angle
            resolution (``Σ_i P(only i fails) · 2 · intervals_i · resolution_i / width_i``).
    """

    values: NDArray[np.float64] = field(repr=False)
    failure_probability: tuple[float, ...]
    search_targets: int
    resolution: float

    @property
    def mean(self) -> float | None:
        """The mean over the targets (``None`` for none)."""
        return float(self.values.mean()) if len(self.values) else None


def reach_completion(result: Any, probabilities: Sequence[float]) -> ReachCompletion:
    """``P(complete | t)`` per target of a :class:`~ftarm.failure.reach.ReachResult`.

    Args:
        result: The reach sweep (its lock ranges play the artificial ranges).
        probabilities: ``(n,)`` failure probabilities, checked by :func:`check_probabilities`.
    """
    from ftarm.failure.reach import SEARCH

    p = tuple(float(v) for v in probabilities)
    values = completion_probability(*reach_shares(result), p)
    survive = 1.0 - np.asarray(p)
    only = [p[i] * float(np.prod(np.delete(survive, i))) for i in range(len(p))]
    widths = [r.upper - r.lower for r in result.ranges]
    res = result.angle_resolution()
    names = [r.name for r in result.ranges]
    search, worst = 0, 0.0
    for t in result.targets:
        if not t.reachable:
            search += t.verdict == SEARCH
            continue
        search += any(SEARCH in j.verdicts and p[j.joint] > 0 for j in t.joints)
        spread = sum(
            only[j.joint] * min(1.0, 2 * len(j.intervals) * res[names[j.joint]] / widths[j.joint])
            for j in t.joints
            if j.intervals and widths[j.joint] > 0
        )
        worst = max(worst, spread)
    return ReachCompletion(values, p, int(search), float(worst))


def map_completion(
    arm: Any,
    work_map: Any,
    probabilities: Sequence[float],
    *,
    settings: Any = None,
    constraints: Any = None,
    executor: Any = None,
    progress: Any = None,
) -> tuple[NDArray[np.float64], ReachCompletion, Any]:
    """``P(complete | cube)`` over a map's cubes, by ``reach``'s sweep at their centres.

    A map measures dexterity after a lock, not reachability, so each cube the map reached is a
    target of :func:`~ftarm.failure.reach.reach_targets` at its centre (the map's pose there the
    first guess), every joint's lock range its limits, with the map's constraints and its held
    orientation (within the map's tolerance) if it holds one.

    Args:
        arm: The arm of the map.
        work_map: The :class:`~ftarm.workmap.result.WorkMap`.
        probabilities: ``(n,)`` failure probabilities, checked by :func:`check_probabilities`.
        settings: The sweep's :class:`~ftarm.failure.reach.ReachSettings` (default: reach's).
        constraints: What a witness satisfies, as for ``reach_targets``.
        executor: Where the chunks run.
        progress: Called with the number of cubes done after each chunk.

    Returns:
        ``(cells,)`` probabilities (NaN for a cube the map did not reach), the completion of
        the reached cubes, and the :class:`~ftarm.failure.reach.ReachResult` behind it.
    """
    from dataclasses import replace

    from ftarm.failure.reach import ReachSettings, reach_targets

    cfg = ReachSettings() if settings is None else settings
    reached = np.flatnonzero(work_map.reachable)
    targets = work_map.grid.centres()[reached]
    if work_map.orientation is None:
        task_arm = arm.with_task("position")
    else:
        task_arm = arm.with_task("pose")
        targets = np.hstack([targets, np.tile(work_map.orientation, (len(targets), 1))])
        cfg = replace(cfg, ik=replace(cfg.ik, orientation_tolerance=work_map.tolerance))
    result = reach_targets(
        task_arm,
        targets,
        settings=cfg,
        guesses=work_map.q[reached],
        constraints=constraints,
        source="map",
        executor=executor,
        progress=progress,
    )
    done = reach_completion(result, probabilities)
    values = np.full(work_map.grid.count, np.nan)
    values[reached] = done.values
    return values, done, result


@dataclass(frozen=True)
class PathCompletion:
    """The probability of finishing a path (docs/theory.md §10): joint i fails with probability
    ``p_i`` at a time uniform over the path and locks at its angle then; the other joints
    finish the path or not, as the failure injection of ``plan`` found.

    Attributes:
        probability: ``P(no failure) + Σ_i P(only i fails) · r_i``, in [0, 1].
        shares: ``r_i`` per joint ``(n,)``: the share of the path's time from which a failure
            of joint i is recovered, each injected failure time standing for the stretch of the
            path nearest it.
        weights: The share of the path's time each failure time stands for ``(T,)``.
    """

    probability: float
    shares: tuple[float, ...]
    weights: tuple[float, ...] = field(repr=False)


def time_weights(times: ArrayLike, start: float, end: float) -> NDArray[np.float64]:
    """The share of ``[start, end]`` [s] nearer each of the sorted ``times`` than any other
    (the first from ``start``, the last to ``end``); equal shares for a path of no duration."""
    t = np.asarray(times, dtype=float)
    if end <= start or len(t) == 0:
        return np.full(len(t), 1.0 / max(len(t), 1))
    edges = np.concatenate(([start], 0.5 * (t[1:] + t[:-1]), [end]))
    return np.diff(edges) / (end - start)


def path_completion(
    recoverable: ArrayLike,
    times: ArrayLike,
    start: float,
    end: float,
    probabilities: Sequence[float],
) -> PathCompletion:
    """``P(finish)`` of one motion from its failure injection.

    Args:
        recoverable: ``(n, T)``: joint i locked at failure time k is recovered.
        times: The failure times ``(T,)`` [s], sorted.
        start, end: The path's first and last waypoint times [s].
        probabilities: ``(n,)`` failure probabilities, checked by :func:`check_probabilities`.
    """
    ok = np.asarray(recoverable, dtype=bool)
    w = time_weights(times, start, end)
    shares = ok.astype(float) @ w
    value = completion_probability([True], shares[None, :], probabilities)[0]
    return PathCompletion(float(value), tuple(float(s) for s in shares), tuple(float(v) for v in w))
