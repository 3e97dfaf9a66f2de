r"""The ideal fault-tolerant design nearest to an arm at a pose.

An arm's Jacobian ``J = U Σ V_1ᵀ`` (full rank m) has a *normalised* form, its polar factor

.. math::  \tilde N = (J J^T)^{-1/2} J = U V_1^T,

the same arm with every singular value set to 1, in its own task axes. The ideal designs for
``(m, n)`` are the set

.. math::  \mathcal W = \{ W \in \mathbb R^{m \times n} : W W^T = I_m,\ \|w_i\|^2 = m/n \},

(orthonormal rows, equal column norms: the optimal fault-tolerant configurations of the seed
paper, which the Givens sweeps of :mod:`ftarm.designs.givens` build). The nearest ideal design is
the
``W`` in :math:`\mathcal W` that minimises the Frobenius distance :math:`\|\tilde N - W\|_F`.
:math:`\mathcal W` is closed under ``W -> Q W`` (a rotation of the task frame) and under
``W -> W D`` (a diagonal sign matrix: a joint turning the other way), so the distance does not
depend on how the SVD chose the arm's singular vectors, and sign flips of columns need no
separate treatment: flipping a column of ``W`` is another member of the set, and at the
nearest design every column makes an angle of at most 90 degrees with the arm's own
(``docs/theory.md`` gives the proofs).

The problem has a dual: the row space of ``W`` is ideal for ``(m, n)`` exactly when its
orthogonal complement is ideal for ``(n - m, n)``, and the distances agree (both are
:math:`\sqrt{2 \sum_j (1 - \cos\theta_j)}` over the principal angles between the row spaces).
The solver works on whichever side has fewer rows.

Method, from several starts (the arm's normalised Jacobian, its null space, the paper's Givens
design started from the arm's ``Vᵀ``, and seeded random designs):

1. alternating projections to a feasible point: the polar factor restores orthonormal rows,
   column scaling restores the norms;
2. a local solve on the constraint manifold: maximise :math:`\operatorname{tr}(\tilde N^T W)`
   (the same as minimising the distance, since :math:`\|W\|_F^2 = m` on the set) subject to
   the equality constraints, by a Riemannian Newton method with the exact Hessian of the
   Lagrangian and a minimum-norm Newton projection back onto the constraints;
3. the result is made exactly feasible by a Givens sweep from its orthogonal completion, and
   its stationarity is checked (the tangential part of the gradient, with least-squares
   Lagrange multipliers).

The nearest of all starts is returned, with the start that found it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm._threads import serial
from ftarm.designs.givens import givens_design
from ftarm.exceptions import InvalidInputError

#: A column of the normalised Jacobian with a norm at most this is a joint that does not move
#: the task at all (its angle to the ideal column is undefined).
ZERO_COLUMN_TOL = 1e-10

#: Default number of seeded random starts, beside the structured ones.
DEFAULT_RANDOM_STARTS = 6

#: Alternating projections: iterations, and the feasibility at which they stop.
_AP_ITERATIONS = 400
_AP_TOL = 1e-12

#: Rank tolerance of J, relative to sigma_1.
_RANK_RTOL = 1e-12


@dataclass(frozen=True)
class Start:
    """One start of the solver and where it ended.

    Attributes:
        label: What the start was (``"normalised Jacobian"``, ``"null space"``, ``"Givens"``,
            ``"random 1"``, ...).
        distance: Frobenius distance from the arm's normalised Jacobian to the design this
            start reached (unitless).
    """

    label: str
    distance: float


@dataclass(frozen=True)
class NearestDesign:
    """The ideal design nearest to an arm's normalised Jacobian.

    Every matrix is in the arm's task axes (rows in the order of the task's rows).

    Attributes:
        m: Task dimension.
        n: Number of joints.
        normalised: The arm's normalised Jacobian :math:`(JJ^T)^{-1/2}J`, ``(m, n)``.
        jacobian: The nearest ideal design ``W`` (orthonormal rows, squared column norms
            ``m/n``), ``(m, n)``.
        vt: An orthogonal ``n x n`` completion of ``W``: its top ``m`` rows are ``jacobian``,
            the others span its null space.
        distance: :math:`\\|\\tilde N - W\\|_F` (unitless; 0 for an ideal arm, at most
            :math:`2\\sqrt m`).
        start: The label of the start that reached ``W``.
        starts: Every start and the distance it reached, in the order tried.
        column_angle: Angle between each column of the normalised Jacobian and the same
            column of ``W`` [rad], in ``[0, pi/2]``; NaN for a zero column (see
            ``zero_columns``).
        norm_ratio: Norm of each normalised column over the ideal norm ``sqrt(m/n)``.
        zero_columns: Joints whose normalised column is zero (they do not move the task): any
            ideal column is equally near, so their angle is undefined.
        rank: Numerical rank of J (below ``m``, the normalised form is not unique).
        feasibility: ``max(|W Wᵀ - I|, |‖w_i‖² - m/n|)`` of the result.
        stationarity: Norm of the tangential part of the gradient of the distance at ``W``,
            with least-squares Lagrange multipliers: 0 at a local optimum.
    """

    m: int
    n: int
    normalised: NDArray[np.float64]
    jacobian: NDArray[np.float64]
    vt: NDArray[np.float64]
    distance: float
    start: str
    starts: tuple[Start, ...]
    column_angle: NDArray[np.float64]
    norm_ratio: NDArray[np.float64]
    zero_columns: tuple[int, ...]
    rank: int
    feasibility: float
    stationarity: float

    def notes(self, joint_names: tuple[str, ...] | list[str] | None = None) -> list[str]:
        """Plain-language caveats: zero columns and rank deficiency."""
        names = list(joint_names) if joint_names is not None else [str(i) for i in range(self.n)]
        out = []
        for i in self.zero_columns:
            out.append(
                f"{names[i]} does not move the task at this pose (its normalised column is "
                "zero): every ideal column is equally near, so its angle is undefined (null)"
            )
        if self.rank < self.m:
            out.append(
                f"J has rank {self.rank} < m = {self.m} at this pose: its normalised form is not "
                "unique, and the comparison uses the SVD's choice of the missing directions"
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON form (NaN angles become ``null``)."""
        return {
            "jacobian": self.jacobian.tolist(),
            "vt": self.vt.tolist(),
            "distance": self.distance,
            "start": self.start,
            "starts": [{"start": s.label, "distance": s.distance} for s in self.starts],
            "feasibility": self.feasibility,
            "stationarity": self.stationarity,
        }


def angles_or_none(angle: NDArray[np.float64]) -> list[float | None]:
    """A list of angles for JSON, with ``None`` where the angle is undefined (NaN)."""
    return [None if math.isnan(a) else float(a) for a in angle]


def column_angles(own: NDArray[np.float64], ideal: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angle [rad] between each column of ``own`` and of ``ideal``; NaN for zero columns."""
    dots = np.sum(own * ideal, axis=0)
    norms = np.linalg.norm(own, axis=0) * np.linalg.norm(ideal, axis=0)
    zero = np.linalg.norm(own, axis=0) <= ZERO_COLUMN_TOL
    cos = dots / np.where(zero, 1.0, norms)
    return np.where(zero, np.nan, np.arccos(np.clip(cos, -1.0, 1.0)))


# -- the two projections -----------------------------------------------------------------------


def _polar(W: NDArray[np.float64]) -> NDArray[np.float64]:
    """Nearest matrix with orthonormal rows (the polar factor)."""
    U, _, Vt = np.linalg.svd(W, full_matrices=False)
    return U @ Vt


def _scale_columns(
    W: NDArray[np.float64], target: float, fill: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Nearest matrix with squared column norms ``target``; a zero column takes ``fill``'s."""
    norms = np.linalg.norm(W, axis=0)
    zero = norms <= 1e-300
    W = np.where(zero[None, :], fill, W)
    norms = np.where(zero, np.linalg.norm(fill, axis=0), norms)
    return W * (math.sqrt(target) / norms)


def _infeasibility(W: NDArray[np.float64], target: float) -> float:
    k = W.shape[0]
    return float(
        max(
            np.max(np.abs(W @ W.T - np.eye(k))),
            np.max(np.abs(np.einsum("ij,ij->j", W, W) - target)),
        )
    )


def _alternate(
    W: NDArray[np.float64], target: float, fill: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Alternating projections onto the two constraint sets, ending on orthonormal rows."""
    W = _polar(W)
    for _ in range(_AP_ITERATIONS):
        W = _polar(_scale_columns(W, target, fill))
        if _infeasibility(W, target) <= _AP_TOL:
            break
    return W


# -- the local solve ---------------------------------------------------------------------------


def _constraint_functions(k: int, n: int, target: float) -> tuple[Any, Any]:
    """Equality constraints ``W Wᵀ = I`` (upper triangle) and ``‖w_i‖² = target`` for
    ``i < n - 1`` (the last one follows: ``trace(W Wᵀ) = k``), and their Jacobian."""
    iu, ju = np.triu_indices(k)
    rows = len(iu) + n - 1

    def fun(x: NDArray[np.float64]) -> NDArray[np.float64]:
        W = x.reshape(k, n)
        G = W @ W.T
        G[np.diag_indices(k)] -= 1.0
        return np.concatenate((G[iu, ju], np.einsum("ij,ij->j", W, W)[:-1] - target))

    def jac(x: NDArray[np.float64]) -> NDArray[np.float64]:
        W = x.reshape(k, n)
        out = np.zeros((rows, k, n))
        r = np.arange(len(iu))
        out[r, iu, :] += W[ju]
        out[r, ju, :] += W[iu]
        cols = np.arange(n - 1)
        out[len(iu) + cols, :, cols] = 2.0 * W[:, :-1].T
        return out.reshape(rows, k * n)

    return fun, jac


def _newton_project(
    x: NDArray[np.float64], fun: Any, jac: Any, tol: float = 1e-14
) -> NDArray[np.float64] | None:
    """Back onto the constraint manifold by minimum-norm Newton corrections (quadratic)."""
    for _ in range(30):
        c = fun(x)
        if float(np.max(np.abs(c))) <= tol:
            return x
        x = x - np.linalg.lstsq(jac(x), c, rcond=None)[0]
        if not np.all(np.isfinite(x)):
            return None
    return x if float(np.max(np.abs(fun(x)))) <= 1e3 * tol else None


def _lagrangian_hessian(k: int, n: int, lam: NDArray[np.float64]) -> NDArray[np.float64]:
    """Hessian of ``lam · c`` for the constraints of :func:`_constraint_functions`.

    ``(W Wᵀ)_ab`` has the Hessian ``(E_ab + E_ba) ⊗ I_n`` and ``‖w_i‖²`` has ``2 I_k ⊗ E_ii``
    (``W`` flattened by rows), so the sum is ``M ⊗ I_n + 2 I_k ⊗ diag(mu)``.
    """
    iu, ju = np.triu_indices(k)
    M = np.zeros((k, k))
    M[iu, ju] += lam[: len(iu)]
    M[ju, iu] += lam[: len(iu)]
    mu = np.zeros(n)
    mu[:-1] = lam[len(iu) :]
    return np.kron(M, np.eye(n)) + 2.0 * np.kron(np.eye(k), np.diag(mu))


def _local_solve(
    X: NDArray[np.float64], W0: NDArray[np.float64], target: float
) -> NDArray[np.float64]:
    """Maximise ``tr(Xᵀ W)`` on the ideal set from the feasible ``W0``.

    A Riemannian Newton method with the exact Hessian of the Lagrangian: at each feasible
    point, least-squares multipliers, the Hessian reduced to the tangent space with its
    eigenvalues made positive (so every step goes downhill, and saddles are left), a
    backtracking step, and a minimum-norm Newton projection back onto the constraints.
    """
    k, n = X.shape
    fun, jac = _constraint_functions(k, n, target)
    g = -X.ravel()  # gradient of the objective -tr(Xᵀ W)
    x = _newton_project(W0.ravel().copy(), fun, jac)
    if x is None:
        return W0
    scale = max(1.0, float(np.linalg.norm(g)))
    for _ in range(100):
        A = jac(x)
        _, sv, Vh = np.linalg.svd(A)
        rank = int(np.sum(sv > 1e-10 * sv[0]))
        T = Vh[rank:].T  # orthonormal basis of the tangent space
        if T.shape[1] == 0:
            break
        lam = np.linalg.lstsq(A.T, -g, rcond=None)[0]
        r = T.T @ g
        if float(np.linalg.norm(r)) <= 1e-14 * scale:
            break
        H = T.T @ _lagrangian_hessian(k, n, lam) @ T
        ev, P = np.linalg.eigh(0.5 * (H + H.T))
        ev = np.maximum(np.abs(ev), 1e-8 * scale)
        y = P @ ((P.T @ r) / ev)  # the step in tangent coordinates
        step = T @ y
        f0 = float(g @ x)
        decrease = float(r @ y)  # > 0: the step goes downhill
        alpha = 1.0
        for _ in range(30):
            trial = _newton_project(x - alpha * step, fun, jac)
            if (
                trial is not None
                and float(g @ trial) <= f0 - 1e-4 * alpha * decrease + 1e-15 * scale
            ):
                x = trial
                break
            alpha *= 0.5
        else:
            break
    return x.reshape(k, n)


def _stationarity(X: NDArray[np.float64], W: NDArray[np.float64]) -> float:
    """Tangential part of the gradient ``X`` at ``W``: ``X - S W - W diag(mu)`` with the
    symmetric ``S`` and ``mu`` fitted by least squares."""
    k, n = W.shape
    iu, ju = np.triu_indices(k)
    basis = []
    for a, b in zip(iu, ju, strict=True):
        E = np.zeros((k, k))
        E[a, b] = E[b, a] = 1.0
        basis.append((E @ W).ravel())
    for i in range(n):
        D = np.zeros((k, n))
        D[:, i] = W[:, i]
        basis.append(D.ravel())
    A = np.array(basis).T
    coef, *_ = np.linalg.lstsq(A, X.ravel(), rcond=None)
    return float(np.linalg.norm(X.ravel() - A @ coef))


# -- the two sides -----------------------------------------------------------------------------


def _complement(W: NDArray[np.float64]) -> NDArray[np.float64]:
    """Orthonormal rows spanning the orthogonal complement of the row space of ``W``."""
    k = W.shape[0]
    Q, _ = np.linalg.qr(W.T, mode="complete")
    return np.ascontiguousarray(Q[:, k:].T)


def _align(X: NDArray[np.float64], W: NDArray[np.float64]) -> NDArray[np.float64]:
    """``Q W`` with the rotation ``Q`` that brings it nearest to ``X`` (Procrustes)."""
    return _polar(X @ W.T) @ W


def _random_start(
    projector: NDArray[np.float64], noise: NDArray[np.float64], k: int
) -> NDArray[np.float64]:
    """A seeded random start of ``k`` orthonormal rows that turns with the problem.

    The top ``k`` eigenvectors of ``P ∘ S`` (``P`` the projector onto the arm's row space,
    ``S`` symmetric noise, ``∘`` the elementwise product). A rotation of the task frame leaves
    ``P`` as it is and a joint's sign flip ``D`` turns it into ``D P D``, so the start becomes
    ``R D``: the same starts for the same problem in any frame, units or joint signs, and so
    the same nearest design (a start drawn without the problem would not be).
    """
    M = projector * (noise + noise.T)
    _, vectors = np.linalg.eigh(M)
    return np.ascontiguousarray(vectors[:, -k:].T)


def _exact(W: NDArray[np.float64], X: NDArray[np.float64]) -> NDArray[np.float64]:
    """``W`` made ideal to rounding by a Givens sweep from its orthogonal completion, then
    aligned with ``X`` (both ``k x n``)."""
    k, n = W.shape
    W = _polar(W)
    design = givens_design(k, n, start=np.vstack((W, _complement(W))), tol=1e-15, max_sweeps=60)
    return _align(X, design.jacobian)


def _check_input(jacobian: ArrayLike, random_starts: int) -> NDArray[np.float64]:
    """The Jacobian as a finite ``(m, n)`` array with ``1 <= m < n``.

    Raises:
        InvalidInputError: otherwise, or for ``random_starts < 0``; for a complex Jacobian or
            one of strings (NumPy would drop the imaginary parts, or parse the text).
    """
    try:
        kind = np.asarray(jacobian).dtype.kind
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"the Jacobian must be a numeric array: {exc}") from None
    if kind == "c":
        raise InvalidInputError(
            "the Jacobian is complex; ftarm designs from real Jacobians: pass its real part "
            "(np.real) if the imaginary parts are rounding noise"
        )
    if kind in "USV":
        raise InvalidInputError("the Jacobian must be a numeric array, not text")
    try:
        J = np.array(jacobian, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"the Jacobian must be a numeric array: {exc}") from None
    if J.ndim != 2 or not np.all(np.isfinite(J)):
        raise InvalidInputError(f"the Jacobian must be one finite (m, n) matrix, got {J.shape}")
    m, n = J.shape
    if not 1 <= m < n:
        raise InvalidInputError(
            f"an ideal design needs 1 <= m < n (a redundant arm), got a {m} x {n} Jacobian"
        )
    if random_starts < 0:
        raise InvalidInputError(f"random_starts must be >= 0, got {random_starts}")
    return J


def nearest_ideal_design(
    jacobian: ArrayLike, *, random_starts: int = DEFAULT_RANDOM_STARTS, seed: int = 0
) -> NearestDesign:
    """The ideal fault-tolerant design nearest to a Jacobian's normalised form.

    Args:
        jacobian: One Jacobian ``(m, n)`` with ``1 <= m < n`` (any units: only its
            normalised form, with unit singular values, matters).
        random_starts: Seeded random starts beside the structured ones (normalised Jacobian,
            null space, Givens design from the arm's ``Vᵀ``).
        seed: Seed of the random starts.

    Returns:
        The :class:`NearestDesign`.

    Raises:
        InvalidInputError: for a bad shape, NaN or inf, ``n <= m``, or a zero Jacobian.
    """
    J = _check_input(jacobian, random_starts)
    m, n = J.shape
    U, s, Vt = np.linalg.svd(J, full_matrices=True)
    if s[0] == 0:
        raise InvalidInputError("the Jacobian is zero: the arm does not move the task at all")
    rank = int(np.sum(s > _RANK_RTOL * s[0]))
    # In task axes: the normalised Jacobian and an orthonormal basis of the null space.
    N = U @ Vt[:m]
    Z = Vt[m:]
    primal = m <= n - m
    k = m if primal else n - m
    X = N if primal else Z
    target = k / n
    rng = np.random.default_rng(seed)
    fill = rng.standard_normal((n, n))

    def to_side(W: NDArray[np.float64], from_primal: bool) -> NDArray[np.float64]:
        return _align(X, W if from_primal == primal else _complement(W))

    # Alternating projections from the arm's normalised Jacobian (m rows, target m/n) and from
    # its null space (n - m rows, target (n - m)/n) are different iterations: both are starts.
    givens = givens_design(m, n, start=Vt)
    candidates: list[tuple[str, NDArray[np.float64]]] = [
        ("normalised Jacobian", to_side(_alternate(N, m / n, fill[:m]), True)),
        ("null space", to_side(_alternate(Z, (n - m) / n, fill[m:]), False)),
        ("Givens", to_side(U @ givens.jacobian, True)),
    ]
    fill = fill[:k]
    projector = X.T @ X
    for i in range(random_starts):
        R = _random_start(projector, rng.standard_normal((n, n)), k)
        candidates.append((f"random {i + 1}", _alternate(_align(X, R), target, fill)))

    starts = []
    best: tuple[float, str, NDArray[np.float64]] | None = None
    with serial():  # small matrices: thread pools cost more than they give
        for label, W0 in candidates:
            W = _exact(_local_solve(X, W0, target), X)
            Wp = W if primal else _align(N, _complement(W))
            d = float(np.linalg.norm(N - Wp))
            starts.append(Start(label, d))
            if best is None or d < best[0] - 1e-12:
                best = (d, label, Wp)
    assert best is not None
    distance, label, W = best
    vt = np.vstack((W, _complement(W)))
    norms = np.linalg.norm(N, axis=0)
    return NearestDesign(
        m=m,
        n=n,
        normalised=N,
        jacobian=W,
        vt=vt,
        distance=distance,
        start=label,
        starts=tuple(starts),
        column_angle=column_angles(N, W),
        norm_ratio=norms / math.sqrt(m / n),
        zero_columns=tuple(int(i) for i in np.flatnonzero(norms <= ZERO_COLUMN_TOL)),
        rank=rank,
        feasibility=_infeasibility(W, m / n),
        stationarity=_stationarity(N, W),
    )
