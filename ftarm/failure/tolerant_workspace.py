"""The failure-tolerant workspace of a planar 3R arm, exactly: closed-form post-failure tests.

Locking one joint of a planar 3R arm leaves a 2R arm with one rigid composite link (see
docs/theory.md §10). Its inverse kinematics has two closed-form solutions, so whether a target is
reachable with a joint locked at an angle, or inside a box of joint angles, is a closed-form
test; and when the joints left span a full turn the set of lock angles that still reach a target
is an intersection of arcs, whose length is the target's *share* of the lock range.

Angles here are *geometric*: a chain read from an arm by :func:`planar_chain` carries the
offsets that turn joint values into them, and its methods take and return joint values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.exceptions import InvalidInputError

TWO_PI = 2.0 * math.pi

#: Angular slack [rad] of a range test: a solution this far outside a limit still counts.
ANGLE_TOL = 1e-9

#: A share at least this close to 1 counts as the whole lock range.
SHARE_TOL = 1e-9

#: Lock angles per joint, evenly spaced, when the joints left do not span a full turn.
LOCK_SAMPLES = 181

Bool = NDArray[np.bool_]
Float = NDArray[np.float64]

#: Joint bounds, one value per joint [rad].
Bounds = Sequence[float] | NDArray[np.float64]


@dataclass(frozen=True)
class ToleranceMap:
    """Verdicts of a box of joint ranges at each target.

    Attributes:
        healthy: ``(N,)``: the target is reachable with every joint inside the box.
        shares: ``(N, 3)``: the share of joint i's range at which a lock there still reaches
            the target (the other joints free within their physical limits).
        tolerant: ``(N,)``: healthy and every share 1: the target is in FTW(C_A).
    """

    healthy: Bool
    shares: Float
    tolerant: Bool


def in_range(angle: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> Bool:
    """Whether ``angle`` lies in ``[lower, upper]`` modulo 2π [rad] (``ANGLE_TOL`` slack)."""
    a, lo, hi = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (angle, lower, upper)))
    full = hi - lo >= TWO_PI - ANGLE_TOL
    offset = np.mod(a - lo + ANGLE_TOL, TWO_PI) - ANGLE_TOL
    return np.asarray(full | (offset <= hi - lo + ANGLE_TOL))


def two_link_reach(
    target: Float,
    links: tuple[ArrayLike, ArrayLike],
    base: tuple[ArrayLike, ArrayLike, ArrayLike],
    elbow: tuple[ArrayLike, ArrayLike, ArrayLike],
) -> Bool:
    """Whether a planar 2R arm reaches each target within its joint ranges.

    The tip is ``L1 e^{i(a + α)} + L2 e^{i(a + α + b + β)}`` for base joint ``a`` and elbow
    ``b``; the two elbow solutions ``b + β = ±acos((r² - L1² - L2²) / (2 L1 L2))`` are each
    checked against the ranges. A composite link of length 0 reaches a set of area 0: no.

    Args:
        target: ``(N, 2)`` targets [m] in the 2R arm's base frame.
        links: ``(L1, L2)`` [m], scalars or ``(N,)``.
        base: ``(α, lo, hi)``: the base joint's offset and range [rad].
        elbow: ``(β, lo, hi)``: the elbow's offset and range [rad].

    Returns:
        ``(N,)`` booleans.
    """
    L1, L2 = (np.asarray(x, dtype=float) for x in links)
    alpha, a_lo, a_hi = base
    beta, b_lo, b_hi = elbow
    r2 = target[:, 0] ** 2 + target[:, 1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        cos_b = (r2 - L1**2 - L2**2) / (2.0 * L1 * L2)
    ok = np.isfinite(cos_b) & (np.abs(cos_b) <= 1.0 + 1e-12)
    B = np.arccos(np.clip(np.where(ok, cos_b, 0.0), -1.0, 1.0))
    heading = np.arctan2(target[:, 1], target[:, 0])
    found = np.zeros(len(target), dtype=bool)
    for sign in (1.0, -1.0):
        Bs = sign * B
        A = heading - np.arctan2(L2 * np.sin(Bs), L1 + L2 * np.cos(Bs))
        found |= in_range(A - alpha, a_lo, a_hi) & in_range(Bs - beta, b_lo, b_hi)
    return ok & found


def _cos_measure(lo: Float, hi: Float, phase: Float, c: Float) -> Float:
    """Length [rad] of ``{θ ∈ [lo, hi] : cos(θ - phase) ≥ c}``."""
    alpha = np.arccos(np.clip(c, -1.0, 1.0))
    alpha = np.where(c > 1.0, 0.0, alpha)

    def cumulative(x: Float) -> Float:  # the length of the set on [-π - phase, x]
        u = x - phase + math.pi
        turns = np.floor(u / TWO_PI)
        rest = u - turns * TWO_PI - math.pi
        return np.asarray(turns * 2.0 * alpha + np.clip(rest + alpha, 0.0, 2.0 * alpha))

    return cumulative(hi) - cumulative(lo)


@dataclass(frozen=True)
class PlanarChain:
    """A planar 3R arm: ``p = base + Σ_k l_k e^{i(g_1 + … + g_k)}`` with ``g_k = q_k + offset_k``.

    Attributes:
        lengths: ``(l_1, l_2, l_3)`` [m], positive.
        lower, upper: The physical joint limits [rad] (joint values).
        offsets: Added to joint values to give geometric angles [rad].
        base: The first joint's position ``(x, y)`` [m].
        names: The joints' names.
    """

    lengths: tuple[float, float, float]
    lower: tuple[float, float, float]
    upper: tuple[float, float, float]
    offsets: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base: tuple[float, float] = (0.0, 0.0)
    names: tuple[str, str, str] = ("joint1", "joint2", "joint3")

    def __post_init__(self) -> None:
        for field in ("lengths", "lower", "upper", "offsets", "names"):
            if len(getattr(self, field)) != 3:
                raise InvalidInputError(f"a planar 3R chain needs three `{field}`")
        if not all(math.isfinite(x) and x > 0 for x in self.lengths):
            raise InvalidInputError(f"link lengths must be positive, got {self.lengths}")
        if any(lo > hi for lo, hi in zip(self.lower, self.upper, strict=True)):
            raise InvalidInputError(f"limits {self.lower} exceed {self.upper}")

    @property
    def reach(self) -> float:
        """The largest distance [m] of the tip from the base."""
        return float(sum(self.lengths))

    def tip(self, q: ArrayLike) -> Float:
        """Tip positions ``(N, 2)`` [m] of joint values ``(N, 3)``."""
        g = np.cumsum(np.atleast_2d(np.asarray(q, dtype=float)) + self.offsets, axis=1)
        l1, l2, l3 = self.lengths
        z = l1 * np.exp(1j * g[:, 0]) + l2 * np.exp(1j * g[:, 1]) + l3 * np.exp(1j * g[:, 2])
        return np.stack([z.real + self.base[0], z.imag + self.base[1]], axis=1)

    # -- the arm with one joint locked --------------------------------------------------
    def locked_reach(
        self,
        targets: ArrayLike,
        joint: int,
        angle: ArrayLike,
        lower: Bounds | None = None,
        upper: Bounds | None = None,
    ) -> Bool:
        """Whether each target is reachable with ``joint`` (0, 1 or 2) at ``angle`` [rad] and the
        other two joints within ``[lower, upper]`` (default: the physical limits)."""
        p = self._local(targets)
        lo = np.array(self.lower if lower is None else lower, dtype=float) + self.offsets
        hi = np.array(self.upper if upper is None else upper, dtype=float) + self.offsets
        th = np.asarray(angle, dtype=float) + self.offsets[joint]
        l1, l2, l3 = self.lengths
        if joint == 0:
            z = (p[:, 0] + 1j * p[:, 1]) * np.exp(-1j * th) - l1
            local = np.stack([z.real, z.imag], axis=1)
            return two_link_reach(local, (l2, l3), (0.0, lo[1], hi[1]), (0.0, lo[2], hi[2]))
        if joint == 1:
            c = l1 + l2 * np.exp(1j * th)
            arg = np.angle(c)
            return two_link_reach(p, (np.abs(c), l3), (arg, lo[0], hi[0]), (th - arg, lo[2], hi[2]))
        d = l2 + l3 * np.exp(1j * th)
        return two_link_reach(p, (l1, np.abs(d)), (0.0, lo[0], hi[0]), (np.angle(d), lo[1], hi[1]))

    def _local(self, targets: ArrayLike) -> Float:
        p = np.atleast_2d(np.asarray(targets, dtype=float))
        if p.ndim != 2 or p.shape[1] != 2:
            raise InvalidInputError(f"targets must have shape (N, 2), got {p.shape}")
        return p - np.asarray(self.base)

    def _full_turn(self, joint: int) -> bool:
        """Whether the two joints other than ``joint`` each span a full turn."""
        return all(
            self.upper[k] - self.lower[k] >= TWO_PI - ANGLE_TOL for k in range(3) if k != joint
        )

    def _arc_bounds(self, r: Float, joint: int) -> tuple[Float, Float, Float]:
        """``(phase, c_lo, c_hi)``: with the others free, a lock at θ reaches radius ``r``
        exactly when ``cos(g - phase) ∈ [c_lo, c_hi]`` (docs/theory.md §10)."""
        l1, l2, l3 = self.lengths
        with np.errstate(divide="ignore", invalid="ignore"):
            if joint == 0:  # |p - l1 e^{iθ}| ∈ [|l2 - l3|, l2 + l3]
                c_lo = (r**2 + l1**2 - (l2 + l3) ** 2) / (2 * l1 * r)
                c_hi = (r**2 + l1**2 - (l2 - l3) ** 2) / (2 * l1 * r)
                inside = abs(l2 - l3) <= l1 <= l2 + l3  # r = 0: every θ or none
                c_lo = np.where(r > 0, c_lo, -2.0 if inside else 2.0)
                c_hi = np.where(r > 0, c_hi, 2.0)
                return np.zeros_like(r), c_lo, c_hi
            a, b, k = (l1, l2, l3) if joint == 1 else (l2, l3, l1)  # L² = a² + b² + 2ab cos θ
            c_lo = ((r - k) ** 2 - a**2 - b**2) / (2 * a * b)
            c_hi = ((r + k) ** 2 - a**2 - b**2) / (2 * a * b)
            return np.zeros_like(r), c_lo, c_hi

    def shares(self, targets: ArrayLike, lower: Bounds, upper: Bounds) -> Float:
        """``(N, 3)``: the share of each joint's artificial range ``[lower_i, upper_i]`` at which a
        lock still reaches each target (exact when the other joints span a full turn, else the
        mean over ``LOCK_SAMPLES`` evenly spaced angles)."""
        p = self._local(targets)
        r = np.hypot(p[:, 0], p[:, 1])
        heading = np.arctan2(p[:, 1], p[:, 0])
        out = np.empty((len(p), 3))
        for joint in range(3):
            lo, hi = float(lower[joint]), float(upper[joint])
            if hi - lo <= 0.0:
                out[:, joint] = self.locked_reach(p + self.base, joint, lo)
            elif self._full_turn(joint):
                phase, c_lo, c_hi = self._arc_bounds(r, joint)
                phase = heading - self.offsets[0] if joint == 0 else phase - self.offsets[joint]
                lo_a, hi_a = np.full_like(r, lo), np.full_like(r, hi)
                measure = _cos_measure(lo_a, hi_a, phase, c_lo) - _cos_measure(
                    lo_a, hi_a, phase, c_hi
                )
                out[:, joint] = np.clip(measure / (hi - lo), 0.0, 1.0)
            else:
                angles = np.linspace(lo, hi, LOCK_SAMPLES)
                hits = [self.locked_reach(p + self.base, joint, a) for a in angles]
                out[:, joint] = np.mean(hits, axis=0)
        return out

    # -- the healthy arm inside a box ----------------------------------------------------
    def box_reach(self, targets: ArrayLike, lower: Bounds, upper: Bounds) -> Bool:
        """Whether each target is reachable with every joint inside ``[lower, upper]``.

        Exact: a target's self-motion meets the box on one of its six faces (a locked-joint test
        with the box's ranges) or, if one closed component lies inside the box, at its extreme
        values of ``q_3``, where link 1 and the composite link 2-3 are aligned.
        """
        p = self._local(targets)
        world = p + self.base
        found = np.zeros(len(p), dtype=bool)
        for joint in range(3):
            for bound in (lower[joint], upper[joint]):
                found |= self.locked_reach(world, joint, bound, lower, upper)
        r = np.hypot(p[:, 0], p[:, 1])
        l1, l2, l3 = self.lengths
        for radius in (r - l1, l1 - r, r + l1):  # L23(q3) = radius: links 1 and 2-3 aligned
            with np.errstate(invalid="ignore"):
                cos3 = (radius**2 - l2**2 - l3**2) / (2 * l2 * l3)
            valid = (radius >= 0) & (np.abs(cos3) <= 1.0)
            g3 = np.arccos(np.clip(cos3, -1.0, 1.0))
            for sign in (1.0, -1.0):
                q3 = sign * g3 - self.offsets[2]
                valid_here = valid & in_range(q3, lower[2], upper[2])
                found |= valid_here & self.locked_reach(world, 2, q3, lower, upper)
        return found

    def evaluate(self, targets: ArrayLike, lower: Bounds, upper: Bounds) -> ToleranceMap:
        """The healthy verdicts, shares and FTW(C_A) membership of each target for the box
        ``[lower, upper]`` (joint values [rad])."""
        healthy = self.box_reach(targets, lower, upper)
        shares = self.shares(targets, lower, upper)
        tolerant = healthy & np.all(shares >= 1.0 - SHARE_TOL, axis=1)
        return ToleranceMap(healthy=healthy, shares=shares, tolerant=tolerant)

    def tolerant(self, targets: ArrayLike, lower: Bounds, upper: Bounds) -> Bool:
        """FTW(C_A) membership alone, faster than :meth:`evaluate`: the box test runs only at the
        targets whose every share is 1."""
        p = np.atleast_2d(np.asarray(targets, dtype=float))
        out = np.all(self.shares(p, lower, upper) >= 1.0 - SHARE_TOL, axis=1)
        if out.any():
            out[out] = self.box_reach(p[out], lower, upper)
        return out


def planar_chain(arm: object, *, samples: int = 24, seed: int = 0) -> PlanarChain:
    """The planar 3R chain of an arm whose tip moves in the xy-plane.

    The tip position is linear in the unknowns ``(base, l_k e^{iα_k})`` for known joint values,
    so a least-squares fit at random configurations finds them; a residual above 1e-9 m means
    the arm is no planar 3R about z.

    Raises:
        InvalidInputError: for an arm that is not a planar 3R chain of revolute joints about z.
    """
    n = getattr(arm, "n", None)
    if n != 3:
        raise InvalidInputError(
            f"ftarm limits designs planar 3R arms (3 revolute joints about z); this arm has {n} "
            "joints, and spatial arms are not supported yet"
        )
    lower, upper = np.asarray(arm.lower), np.asarray(arm.upper)  # type: ignore[attr-defined]
    Q = np.random.default_rng(seed).uniform(lower, upper, size=(samples, 3))
    P = np.array([arm.tip_pose(q)[1] for q in Q])  # type: ignore[attr-defined]
    g = np.cumsum(Q, axis=1)
    M = np.concatenate([np.ones((samples, 1)), np.exp(1j * g)], axis=1)
    z = P[:, 0] + 1j * P[:, 1]
    coef, *_ = np.linalg.lstsq(M, z, rcond=None)
    residual = float(np.max(np.abs(M @ coef - z))) if samples else math.inf
    if residual > 1e-9 or np.ptp(P[:, 2]) > 1e-9 or np.min(np.abs(coef[1:])) < 1e-9:
        raise InvalidInputError(
            f"{getattr(arm, 'name', 'the arm')} is not a planar 3R arm about z (fit residual "
            f"{residual:.2g} m); the exact planar evaluator does not apply"
        )
    angles = np.angle(coef[1:])
    offsets = (angles[0], angles[1] - angles[0], angles[2] - angles[1])
    names = tuple(arm.joint_names)  # type: ignore[attr-defined]
    return PlanarChain(
        lengths=(float(abs(coef[1])), float(abs(coef[2])), float(abs(coef[3]))),
        lower=(float(lower[0]), float(lower[1]), float(lower[2])),
        upper=(float(upper[0]), float(upper[1]), float(upper[2])),
        offsets=(float(offsets[0]), float(offsets[1]), float(offsets[2])),
        base=(float(coef[0].real), float(coef[0].imag)),
        names=(names[0], names[1], names[2]),
    )
