r"""Optimal designs for two failures: the best worst case when any two joints lock at once.

The Givens designs are optimal for one failure; for two they can be poor (eq. 20 loses all
dexterity when both joints of a pair fail). For an isotropic design :math:`JJ^T = I` with
columns :math:`c_i`, locking joints f and g leaves
:math:`\sigma_m^2 = 1 - \lambda_{\max}(G_{fg})`, :math:`G_{fg}` the 2 x 2 Gram matrix of
:math:`c_f, c_g` (for m >= 2), so the best two-failure design is a max-min over frames: the
columns should be spread apart as evenly as possible. ``docs/theory.md`` (section 6) proves the
bound of :func:`two_failure_bound`,

.. math::  \min_{f<g} \sigma_m({}^{fg}J) \le \sigma_1 \sqrt{1 - \frac mn
           - \frac1n\sqrt{\frac{m(n-m)}{n-1}}},

for any m x n Jacobian, with equality exactly for equiangular tight frames (ETFs): all
:math:`R_i = m/n` and all :math:`|c_f \cdot c_g|` equal. Where a real ETF with ``n = 2m``
comes from a Paley conference matrix (``n - 1`` a prime of the form 4k + 1: (3, 6), the
icosahedron's six diagonals, (7, 14), (9, 18), ...), ftarm builds it; otherwise it maximises
the two-failure index over m x n matrices from many starts (:mod:`ftarm.measures.maxmin`, analytic
gradients) and returns the normalised form :math:`V_1^T` of the best, which is orthonormal
and at least as good (:math:`\sigma_m(J_s) \le \sigma_1 \sigma_m(V_1^T D_s)`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.checks import is_count
from ftarm.designs.givens import givens_design, haar_orthogonal
from ftarm.exceptions import InvalidInputError
from ftarm.measures.locked import ideal_worst_case
from ftarm.measures.maxmin import exact_index, maximise_index, polish_exact_index

#: Starts of the max-min search by default.
DEFAULT_STARTS = 24


def two_failure_bound(m: int, n: int) -> float:
    """The upper bound on the two-failure index of any m x n Jacobian (``docs/theory.md``).

    Returns:
        :math:`\\sqrt{1 - m/n - \\sqrt{m(n-m)/(n-1)}/n}`, or 0 when ``n - 2 < m``.
    """
    _check(m, n)
    if n - 2 < m:
        return 0.0
    return math.sqrt(max(0.0, 1.0 - m / n - math.sqrt(m * (n - m) / (n - 1)) / n))


def _check(m: int, n: int) -> None:
    for label, value in (("m", m), ("n", n)):
        if not is_count(value, 1):
            raise InvalidInputError(f"{label} must be a positive integer, got {value!r}")
    if not m < n:
        raise InvalidInputError(f"a design needs m < n, got m={m}, n={n}")


def _is_prime(q: int) -> bool:
    return q >= 2 and all(q % p for p in range(2, math.isqrt(q) + 1))


def equiangular_frame(m: int, n: int) -> NDArray[np.float64] | None:
    """A real equiangular tight frame as an m x n Jacobian with ``J J^T = I``, or None.

    Built from the Paley conference matrix C of order ``n = q + 1``, q a prime with
    ``q = 1 (mod 4)``: C is symmetric with ``C^2 = q I``, so ``P = (I + C/sqrt q)/2`` is a
    projector of rank ``n/2 = m``; J spans its range. Every column then has squared norm
    ``1/2`` and every pair ``|c_f . c_g| = 1/(2 sqrt q)``.
    """
    q = n - 1
    if n != 2 * m or q % 4 != 1 or not _is_prime(q):
        return None
    C = np.zeros((n, n))
    C[0, 1:] = 1.0
    C[1:, 0] = 1.0
    residues = {(k * k) % q for k in range(1, q)}
    for i in range(q):
        for j in range(q):
            if i != j:
                C[i + 1, j + 1] = 1.0 if (i - j) % q in residues else -1.0
    P = 0.5 * (np.eye(n) + C / math.sqrt(q))
    w, U = np.linalg.eigh(P)
    return np.ascontiguousarray(U[:, w > 0.5].T)


def orthonormal_rows(J: NDArray[np.float64]) -> NDArray[np.float64]:
    """The normalised form ``V_1^T`` of J (same row space, unit singular values)."""
    _, _, Vt = np.linalg.svd(J, full_matrices=False)
    return np.ascontiguousarray(Vt)


def complete(J: NDArray[np.float64]) -> NDArray[np.float64]:
    """An orthogonal ``V^T`` whose top rows are J (orthonormal rows) and the rest its null space."""
    _, _, Vt = np.linalg.svd(J, full_matrices=True)
    return np.vstack([J, Vt[J.shape[0] :]])


@dataclass(frozen=True)
class TwoFailureDesign:
    """The best design found for two joints locked at once.

    Attributes:
        m: Task dimension.
        n: Number of joints.
        vt: Orthogonal ``n x n`` matrix; its top m rows are the Jacobian.
        jacobian: The design (``J J^T = I``).
        value: Its worst case over every pair of locked joints (unitless; the index, since
            :math:`\\sigma_1 = 1`).
        bound: :func:`two_failure_bound` (reached exactly by an equiangular tight frame).
        weak_bound: ``ideal_worst_case(m, n, 2)``, the general k-failure bound.
        givens_value: The two-failure worst case of the single-failure Givens design of the
            same seed.
        source: ``"equiangular tight frame (Paley)"`` or ``"max-min search"``.
        starts: Starts of the search (0 for a frame).
        start_values: Two-failure value reached from each start, best first.
        seed: Seed of the starts and of the Givens design.
    """

    m: int
    n: int
    vt: NDArray[np.float64]
    jacobian: NDArray[np.float64]
    value: float
    bound: float
    weak_bound: float
    givens_value: float
    source: str
    starts: int
    start_values: tuple[float, ...]
    seed: int

    def to_dict(self) -> dict[str, Any]:
        """JSON form (``value``, ``bound``, ``weak_bound``, ``givens_value``, ``source``...)."""
        return {
            "m": self.m,
            "n": self.n,
            "vt": self.vt.tolist(),
            "jacobian": self.jacobian.tolist(),
            "value": self.value,
            "bound": self.bound,
            "weak_bound": self.weak_bound,
            "givens_value": self.givens_value,
            "source": self.source,
            "starts": self.starts,
            "start_values": list(self.start_values),
            "seed": self.seed,
        }


def search_two_failures(
    m: int, n: int, *, starts: int = DEFAULT_STARTS, seed: int = 0
) -> tuple[NDArray[np.float64], tuple[float, ...]]:
    """Maximise the two-failure index over m x n matrices from ``starts`` seeded starts.

    The starts alternate between Haar-random orthonormal rows and single-failure Givens
    designs; each search on the smoothed objective is polished on the exact max-min
    (:func:`~ftarm.measures.maxmin.polish_exact_index`). Returns the best design's
    normalised form and the value from each start, best first.
    """
    rng = np.random.default_rng(seed)
    results = []
    for k in range(starts):
        if k % 2:
            x0 = givens_design(m, n, seed=int(rng.integers(2**31))).jacobian
        else:
            x0 = haar_orthogonal(n, rng)[:m]
        x = maximise_index(x0.ravel(), lambda y: y.reshape(m, n), lambda y, G: G.ravel(), n, 2)
        J = polish_exact_index(orthonormal_rows(x.reshape(m, n)), 2)
        results.append((exact_index(J, 2), J))
    results.sort(key=lambda item: -item[0])
    return results[0][1], tuple(v for v, _ in results)


def two_failure_design(
    m: int, n: int, *, starts: int = DEFAULT_STARTS, seed: int = 0
) -> TwoFailureDesign:
    """The best m x n design for two joints locked at once.

    Args:
        m: Task dimension.
        n: Number of joints, ``n >= m + 2`` (two locked joints must leave m).
        starts: Starts of the max-min search (not used when an ETF exists).
        seed: Seed of the starts and of the Givens design compared with.

    Returns:
        The :class:`TwoFailureDesign`.

    Raises:
        InvalidInputError: for bad sizes or fewer than ``m + 2`` joints.
    """
    _check(m, n)
    if n - 2 < m:
        raise InvalidInputError(
            f"two locked joints of {n} leave {n - 2}, fewer than the task dimension m = {m}: "
            f"every pair of failures leaves the arm singular; give at least {m + 2} joints"
        )
    if not is_count(starts, 1):
        raise InvalidInputError(f"starts must be a positive integer, got {starts!r}")
    givens = givens_design(m, n, seed=seed).jacobian
    frame = equiangular_frame(m, n)
    values: tuple[float, ...]
    if frame is not None:
        J, values = frame, (exact_index(frame, 2),)
        source, used = "equiangular tight frame (Paley)", 0
    else:
        J, values = search_two_failures(m, n, starts=starts, seed=seed)
        source, used = "max-min search", starts
    return TwoFailureDesign(
        m=m,
        n=n,
        vt=complete(J),
        jacobian=J,
        value=exact_index(J, 2),
        bound=two_failure_bound(m, n),
        weak_bound=ideal_worst_case(m, n, 2),
        givens_value=exact_index(givens, 2),
        source=source,
        starts=used,
        start_values=values,
        seed=seed,
    )
