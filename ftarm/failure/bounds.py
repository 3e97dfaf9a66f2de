r"""Cheap proofs that a target is out of reach: distance bounds of a serial chain.

Whatever the joints do, the tip lies within a fixed distance of a joint's origin: the sum of
the lengths of the links after it (the distances between successive joint origins, then the
tip's offset, plus the travel of every prismatic joint after it). Two proofs follow:

- **healthy**: the target is farther from joint 1's origin (fixed in the world) than the
  reach of the whole chain, so no configuration puts the tip on it;
- **base locked**: with joint 1 locked at :math:`\theta`, joint 2's origin sits at a point
  :math:`p(\theta)` fixed in the world (a circle about joint 1's axis, or a line along a
  prismatic axis). The target is out of reach when it is farther from :math:`p(\theta)` than
  the chain after joint 2 reaches. Over an interval of angles, a dense sample with the bound's
  Lipschitz constant (:math:`\lVert dp/d\theta \rVert`) proves every angle of it.

Distances are taken over the task's linear rows (a planar task's x, y), which only shortens
them, and the target counts as reached within the position tolerance. The bound is one-sided:
a target it does not exclude may still be out of reach (that is a search verdict).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: Pieces per radian that an interval is first cut into when it is certified (at least 16).
SAMPLES_PER_RAD = 200

#: Smallest half-width of a piece of an interval [rad or m]: a proof needing finer pieces
#: gives up (the interval stays a search verdict).
MIN_PIECE = 1e-9

#: Largest number of pieces open at once (beyond it, the proof gives up).
MAX_PIECES = 100_000


@dataclass(frozen=True)
class DistanceBound:
    """The distance bounds of a serial chain, for its task's linear rows.

    Attributes:
        rows: The task's linear rows (indices into x, y, z).
        base: Joint 1's origin in the world ``(3,)`` [m].
        reach: Largest distance of the tip from joint 1's origin [m].
        centre, u, v: Joint 2's origin as joint 1 moves: ``centre + u cos(t) + v sin(t)``
            (revolute), or ``centre + u t`` (prismatic) ``(3,)`` [m].
        prismatic: Whether joint 1 is prismatic.
        reach_after: Largest distance of the tip from joint 2's origin [m].
    """

    rows: NDArray[np.int64] = field(repr=False)
    base: NDArray[np.float64] = field(repr=False)
    reach: float
    centre: NDArray[np.float64] = field(repr=False)
    u: NDArray[np.float64] = field(repr=False)
    v: NDArray[np.float64] = field(repr=False)
    prismatic: bool
    reach_after: float

    @classmethod
    def of(cls, arm: Any) -> DistanceBound | None:
        """The bounds of an arm whose model is the chain of its joints (else ``None``)."""
        import pinocchio as pin

        model = arm.kin.model
        n = arm.n
        tip = model.getFrameId(arm.tip)
        serial = model.njoints - 1 == n and n >= 2 and model.frames[tip].parentJoint == n
        if not serial or any(model.parents[i] != i - 1 for i in range(1, n + 1)):
            return None
        links = [
            float(np.linalg.norm(model.jointPlacements[i].translation)) for i in range(2, n + 1)
        ]
        links.append(float(np.linalg.norm(model.frames[tip].placement.translation)))
        travel = np.where(arm.kin.prismatic, np.maximum(abs(arm.kin.lower), abs(arm.kin.upper)), 0)
        reach_after = float(sum(links[1:]) + travel[1:].sum())
        data = model.createData()

        def origin(theta: float) -> NDArray[np.float64]:
            q = np.clip(np.zeros(n), arm.kin.lower, arm.kin.upper)
            q[0] = theta
            pin.forwardKinematics(model, data, arm.to_pinocchio(q))
            return np.array(data.oMi[2].translation)

        prismatic = bool(arm.kin.prismatic[0])
        if prismatic:
            p0 = origin(0.0)
            centre, u, v = p0, origin(1.0) - p0, np.zeros(3)
        else:
            a, b, c = origin(0.0), origin(0.5 * math.pi), origin(math.pi)
            centre = 0.5 * (a + c)
            u, v = a - centre, b - centre
        rows = np.array([i for i in arm.task.rows if i < 3], dtype=np.int64)
        base = np.array(model.jointPlacements[1].translation)
        reach = float(sum(links) + travel.sum())
        return cls(rows, base, reach, centre, u, v, prismatic, reach_after)

    def healthy_gap(self, position: NDArray[np.float64]) -> NDArray[np.float64]:
        """How far [m] targets ``(T, k)`` lie beyond the whole chain's reach (negative within)."""
        return np.linalg.norm(position - self.base[self.rows], axis=-1) - self.reach

    def origin_after(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Joint 2's origin ``(K, 3)`` [m] with joint 1 at angles ``theta (K,)``."""
        t = np.asarray(theta, dtype=float)[:, None]
        if self.prismatic:
            return self.centre + self.u * t
        return self.centre + self.u * np.cos(t) + self.v * np.sin(t)

    def base_gap(
        self, position: NDArray[np.float64], theta: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """How far [m] a target ``(k,)`` lies beyond the reach of the chain after joint 2, with
        joint 1 locked at each angle ``theta (K,)`` (negative within)."""
        p = self.origin_after(theta)[:, self.rows]
        return np.linalg.norm(position - p, axis=1) - self.reach_after

    @property
    def lipschitz(self) -> float:
        """Largest speed of joint 2's origin over the linear rows [m per rad or m per m]."""
        return float(np.linalg.norm(self.u[self.rows]) + np.linalg.norm(self.v[self.rows]))

    def certifies(self, position: NDArray[np.float64], lo: float, hi: float, tol: float) -> bool:
        """Whether every angle of ``[lo, hi]`` leaves the target ``(k,)`` more than ``tol`` [m]
        out of reach with joint 1 locked there.

        A piece of half-width h around an angle is proven when the gap there exceeds
        ``tol + lipschitz * h``; a piece that is not is halved, down to :data:`MIN_PIECE`. The
        answer is no as soon as an angle's own gap is within ``tol`` (no proof exists there).
        """
        if hi < lo:
            return False
        count = max(16, math.ceil((hi - lo) * SAMPLES_PER_RAD))
        half = (hi - lo) / (2 * count)
        centre = lo + half * (2 * np.arange(count) + 1)
        lip = self.lipschitz
        while centre.size:
            gap = self.base_gap(position, centre)
            if np.any(gap <= tol) or half < MIN_PIECE or centre.size > MAX_PIECES:
                return False
            open_ = centre[gap <= tol + lip * half]
            half /= 2
            centre = np.concatenate((open_ - half, open_ + half))
        return True
