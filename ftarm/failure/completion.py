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
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.exceptions import InvalidInputError


def check_probabilities(
    probabilities: Mapping[str, float], joints: Sequence[str], *, failures: int = 1
) -> tuple[float, ...]:
    """The failure probability of each of ``joints`` (0 for a joint not named).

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
            "smaller probabilities or `failures` 2",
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
