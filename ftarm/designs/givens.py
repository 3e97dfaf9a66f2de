r"""Ideal fault-tolerant designs by sweeps of Givens rotations (Section III of the seed paper).

Start from an orthogonal ``n x n`` matrix, read as :math:`V^T`; its top ``m`` rows are an
isotropic Jacobian. A plane rotation of columns ``i`` and ``k`` keeps :math:`V^T` orthogonal;
with the angle chosen below it makes the two columns of the top ``m`` rows equal in norm.
Sweeps over all pairs converge to a matrix whose columns all have squared range norm
:math:`R_i = m/n`: an optimal fault-tolerant configuration.

The angle (derived in ``docs/paper.md``): with :math:`a = \|j_i\|^2`, :math:`b = \|j_k\|^2`
and :math:`p = j_i \cdot j_k`, the rotation of eqs. (11)-(12) gives
:math:`\|j_i'\|^2 - \|j_k'\|^2 = (a-b)\cos 2\theta + 2p\sin 2\theta`, so

.. math::  \theta = \tfrac12 \operatorname{atan2}\big((b-a)\,\mathrm{sgn}(p),\ 2|p|\big),

which never divides, is the smallest such rotation (:math:`|\theta| \le \pi/4`), and solves
the corrected eq. (13): :math:`\tan^2\theta - \frac{4p}{a-b}\tan\theta - 1 = 0`. Since the
rotation preserves :math:`a + b`, each step replaces both norms by their mean, so the spread of
the norms shrinks every sweep. The same angle equalises the null-space shares
:math:`N_i = 1 - R_i`, so it is computed on whichever block (range rows or null-space rows)
is smaller, as the paper suggests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.checks import is_integer
from ftarm.defaults import DEFAULT_MAX_JOINTS
from ftarm.exceptions import (
    ConvergenceError,
    InvalidInputError,
    NotOrthogonalError,
    SizeLimitError,
)
from ftarm.io.files import human_size

#: Orthogonality a caller's start matrix must meet, ``max |S S^T - I|``.
START_ORTHOGONALITY_TOL = 1e-8


@dataclass(frozen=True)
class GivensDesign:
    """An optimal fault-tolerant design from the Givens sweep algorithm.

    Attributes:
        m: Task-space dimension.
        n: Number of joints.
        vt: The orthogonal ``n x n`` matrix :math:`V^T`; its top ``m`` rows are the Jacobian
            and its last ``n - m`` rows span the null space.
        jacobian: The isotropic ``m x n`` Jacobian, ``vt[:m]`` (unit singular values).
        sweeps: Number of sweeps run, the last one needing no rotation.
        rotations: Number of plane rotations applied in all.
        spread: ``max R_i - min R_i`` after each sweep (unitless), one entry per sweep.
        orthogonality_error: ``max |vt vt^T - I|`` of the result.
    """

    m: int
    n: int
    vt: NDArray[np.float64]
    jacobian: NDArray[np.float64]
    sweeps: int
    rotations: int
    spread: tuple[float, ...]
    orthogonality_error: float

    def to_dict(self) -> dict[str, Any]:
        """Return the JSON-ready dictionary (``m``, ``n``, ``vt``, ``jacobian``, ``sweeps``...)."""
        return {
            "m": self.m,
            "n": self.n,
            "vt": self.vt.tolist(),
            "jacobian": self.jacobian.tolist(),
            "sweeps": self.sweeps,
            "rotations": self.rotations,
            "spread": list(self.spread),
            "orthogonality_error": self.orthogonality_error,
        }


def rotation_angle(a: float, b: float, p: float) -> float:
    r"""Angle of the plane rotation that makes two columns equal in norm.

    Args:
        a: Squared norm of column i, :math:`\|j_i\|^2`.
        b: Squared norm of column k, :math:`\|j_k\|^2`.
        p: Their dot product :math:`j_i \cdot j_k`.

    Returns:
        :math:`\theta` in ``[-pi/4, pi/4]`` [rad] such that the columns
        :math:`j_i' = j_i\cos\theta + j_k\sin\theta` and
        :math:`j_k' = j_k\cos\theta - j_i\sin\theta`
        (eqs. 11-12) have equal norms.
    """
    sign = 1.0 if p >= 0 else -1.0
    return 0.5 * math.atan2((b - a) * sign, 2.0 * abs(p))


def haar_orthogonal(n: int, rng: np.random.Generator) -> NDArray[np.float64]:
    """Draw an ``n x n`` orthogonal matrix from the Haar measure (QR with sign correction).

    Args:
        n: Size.
        rng: Random generator.

    Returns:
        A random orthogonal matrix.
    """
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.where(np.diag(r) == 0, 1.0, np.diag(r)))


def _check_sizes(m: int, n: int) -> None:
    for label, value in (("m", m), ("n", n)):
        if not is_integer(value):
            raise InvalidInputError(f"{label} must be an integer, got {value!r}")
    if not 1 <= m < n:
        raise InvalidInputError(
            f"a design needs 1 <= m < n (a redundant arm), got m={m}, n={n}; "
            "give more joints than task dimensions"
        )


def _start_matrix(n: int, start: ArrayLike | None, seed: int | None) -> NDArray[np.float64]:
    if start is None:
        return haar_orthogonal(n, np.random.default_rng(seed))
    try:
        S = np.array(start, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"the start matrix must be numeric: {exc}") from None
    if S.shape != (n, n):
        raise InvalidInputError(f"the start matrix must be {n} x {n}, got shape {S.shape}")
    if not np.all(np.isfinite(S)):
        raise InvalidInputError("the start matrix contains NaN or inf")
    error = float(np.max(np.abs(S @ S.T - np.eye(n))))
    if error > START_ORTHOGONALITY_TOL:
        raise NotOrthogonalError(
            f"the start matrix is not orthogonal (max |S S^T - I| = {error:.2e} > "
            f"{START_ORTHOGONALITY_TOL:.0e}); pass an orthogonal matrix such as V^T of an SVD"
        )
    return S


def givens_design(
    m: int,
    n: int,
    *,
    start: ArrayLike | None = None,
    seed: int | None = None,
    tol: float = 1e-14,
    max_sweeps: int = 100,
    order: str = "shuffled",
    max_joints: int = DEFAULT_MAX_JOINTS,
) -> GivensDesign:
    """Build an optimal fault-tolerant ``m x n`` Jacobian by sweeps of Givens rotations.

    Args:
        m: Task-space dimension, ``1 <= m < n``.
        n: Number of joints.
        start: Orthogonal ``n x n`` start matrix read as :math:`V^T` (for example an arm's own
            ``V^T`` at a pose). Default: a Haar-random orthogonal matrix drawn with ``seed``.
        seed: Seed of the random start and of the shuffled pair order (``None`` means 0,
            so designs are reproducible).
        tol: A pair whose squared column norms differ by at most ``tol`` is not rotated;
            the run converges when a whole sweep rotates no pair.
        max_sweeps: Give up after this many sweeps.
        order: ``"shuffled"`` (default) visits the ``n(n-1)/2`` pairs of each sweep in a
            seeded random order; ``"cyclic"`` in the paper's row order of eq. (14). Each step
            replaces two norms by their mean, and the cyclic order of such averaging converges
            slowly (sublinearly: ``scripts/verify/givens_order.py`` measures it) while the shuffled
            order converges in a few sweeps.
        max_joints: Refuse designs with more joints than this (an ``n x n`` matrix and
            about ``n^3`` operations per sweep).

    Returns:
        The :class:`GivensDesign`.

    Raises:
        InvalidInputError: for bad sizes or a badly shaped start.
        NotOrthogonalError: when ``start`` is not orthogonal.
        ConvergenceError: when ``max_sweeps`` sweeps did not converge; the message says how
            far the spread of the column norms got.
    """
    _check_sizes(m, n)
    if n > max_joints:
        raise SizeLimitError(
            f"a design of n = {n} joints holds an n x n matrix ({human_size(8 * n * n)}) "
            f"and takes about n^3 = {float(n) ** 3:.1e} operations per sweep, over the cap of "
            f"{max_joints} joints; raise `max_joints` if the machine can take it",
            parameter="max_joints",
            value=n,
            limit=max_joints,
        )
    from ftarm.checks import check_seed

    check_seed(seed)
    if not tol > 0:
        raise InvalidInputError(f"tol must be positive, got {tol}")
    if order not in ("shuffled", "cyclic"):
        raise InvalidInputError(f"order must be 'shuffled' or 'cyclic', got {order!r}")
    if seed is None:
        seed = 0
    if max_sweeps < 1:
        raise InvalidInputError(f"max_sweeps must be at least 1, got {max_sweeps}")
    # Work on X = V (columns of V^T are rows of X, contiguous). Rotations act on all rows' ...
    X = np.ascontiguousarray(_start_matrix(n, start, seed).T)
    # ... but the angle only needs the smaller block: range (first m) or null (last n - m).
    block = slice(0, m) if m <= n - m else slice(m, n)
    norms = np.einsum("ij,ij->i", X[:, block], X[:, block])

    pairs = [(i, k) for i in range(n - 1) for k in range(i + 1, n)]
    order_rng = np.random.default_rng(seed)
    spread: list[float] = []
    rotations = 0
    for sweep in range(1, max_sweeps + 1):
        rotated = 0
        if order == "shuffled":
            sequence = [pairs[j] for j in order_rng.permutation(len(pairs))]
        else:
            sequence = pairs
        for i, k in sequence:
            a = norms[i]
            b = norms[k]
            if abs(a - b) <= tol:
                continue
            p = float(X[i, block] @ X[k, block])
            theta = rotation_angle(a, b, p)
            c, s = math.cos(theta), math.sin(theta)
            xi = X[i].copy()
            X[i] = c * xi + s * X[k]
            X[k] = c * X[k] - s * xi
            norms[i] = X[i, block] @ X[i, block]
            norms[k] = X[k, block] @ X[k, block]
            rotated += 1
        rotations += rotated
        spread.append(float(norms.max() - norms.min()))
        if rotated == 0:
            vt = np.ascontiguousarray(X.T)
            return GivensDesign(
                m=m,
                n=n,
                vt=vt,
                jacobian=vt[:m].copy(),
                sweeps=sweep,
                rotations=rotations,
                spread=tuple(spread),
                orthogonality_error=float(np.max(np.abs(vt @ vt.T - np.eye(n)))),
            )
    raise ConvergenceError(
        f"the Givens sweeps did not converge for m={m}, n={n} in {max_sweeps} sweeps: "
        f"the spread of the column norms is {spread[-1]:.3e} (tol {tol:.1e}); "
        "raise max_sweeps or loosen tol"
    )
