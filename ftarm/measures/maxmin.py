r"""A smoothed max-min of the locked singular values: the fault-tolerance index as an objective.

The designs and the arms of :mod:`ftarm.designs.two_failures` and
:mod:`ftarm.synthesis.realisability` maximise
the index :math:`\min_s \sigma_m(J_s) / \sigma_1(J)` (``J_s``: ``J`` without the columns of the
locked subset ``s``) over some parametrisation ``J(x)``. The minimum (and :math:`\sigma_1`,
the maximum of the singular values) is not smooth where it changes hands, and that is where
the optima sit. Here both are replaced by log-sum-exp in the log domain,

.. math::  F_\beta(x) = -\tfrac1\beta \log\sum_s e^{-\beta h_s}
           - \tfrac1\beta \log\sum_k e^{\beta g_k},
           \quad h_s = \log\sigma_m(J_s)^2,\ g_k = \log\lambda_k(JJ^T),

which is smooth, invariant to the scale of ``J`` (like the index), and within
:math:`(\log S + \log m)/\beta` of :math:`2\log(\text{index})`. BFGS maximises it for a rising
sequence of :math:`\beta`; the caller measures the exact index of the result. (scipy's BFGS,
not L-BFGS-B: on small problems the Fortran L-BFGS-B spends most of its time waking BLAS
threads, which on a loaded 2-core machine made it 15 times slower.)

Gradients are analytic: :math:`\partial\sigma_m(A)/\partial A = u_m v_m^T` and
:math:`\partial\lambda_k(JJ^T)/\partial J = 2 u_k u_k^T J` (simple singular values), pulled
back through the parametrisation by the caller's ``pullback``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from itertools import combinations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

#: The continuation of the smoothing parameter (log units): the last one is within about
#: 5e-5 of the exact log index for the sizes ftarm designs.
BETAS = (30.0, 300.0, 3000.0, 30000.0)

#: BFGS iterations per smoothing level.
MAXITER = 400

Parametrisation = Callable[[NDArray[np.float64]], NDArray[np.float64]]
Pullback = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]


def locked_subsets(n: int, failures: int) -> tuple[tuple[int, ...], ...]:
    """All subsets of ``failures`` joints out of ``n``, in lexicographic order."""
    return tuple(combinations(range(n), failures))


def kept_columns(n: int, subsets: Sequence[tuple[int, ...]]) -> NDArray[np.intp]:
    """For each subset, the columns that stay, shape ``(S, n - k)``."""
    return np.array([[j for j in range(n) if j not in s] for s in subsets], dtype=np.intp)


def smoothed_log_index(
    J: NDArray[np.float64], keep: NDArray[np.intp], beta: float
) -> tuple[float, NDArray[np.float64]]:
    """The smoothed objective :math:`F_\\beta` and its gradient with respect to ``J``.

    Args:
        J: The Jacobian ``(m, n)``.
        keep: Kept columns per locked subset, from :func:`kept_columns`.
        beta: Smoothing parameter [1/log unit].

    Returns:
        ``(F, dF/dJ)``; ``F`` is about ``2 log(index)``, ``-inf`` when a locked Jacobian is
        singular (the gradient is then zero).
    """
    m = J.shape[0]
    sub = J[:, keep].transpose(1, 0, 2)  # (S, m, n - k)
    U, s, Vt = np.linalg.svd(sub, full_matrices=False)
    sm = s[:, m - 1]
    lam, W = np.linalg.eigh(J @ J.T)
    if np.any(sm <= 0) or lam[-1] <= 0:
        return -np.inf, np.zeros_like(J)
    h = 2.0 * np.log(sm)
    g = np.log(np.maximum(lam, lam[-1] * 1e-300))
    a = -beta * h
    amax = a.max()
    wa = np.exp(a - amax)
    soft_min = -(amax + np.log(wa.sum())) / beta
    wa /= wa.sum()
    b = beta * g
    bmax = b.max()
    wb = np.exp(b - bmax)
    soft_max = (bmax + np.log(wb.sum())) / beta
    wb /= wb.sum()
    grad = np.zeros_like(J)
    # d h_s / d J_s = 2 u v^T / sigma, placed in the kept columns
    dh = 2.0 * (U[:, :, m - 1, None] * Vt[:, None, m - 1, :]) / sm[:, None, None]
    np.add.at(grad.T, keep, (wa[:, None, None] * dh).transpose(0, 2, 1))
    # d g_k / d J = 2 w_k w_k^T J / lambda_k
    weights = np.where(lam > 0, wb / np.where(lam > 0, lam, 1.0), 0.0)
    grad -= 2.0 * (W * weights) @ W.T @ J
    return soft_min - soft_max, grad


def maximise_index(
    x0: NDArray[np.float64],
    jacobian: Parametrisation,
    pullback: Pullback,
    n: int,
    failures: int = 1,
    *,
    betas: Sequence[float] = BETAS,
    maxiter: int = MAXITER,
) -> NDArray[np.float64]:
    """Maximise the fault-tolerance index of ``J(x)`` from ``x0`` (smoothed, by continuation).

    Args:
        x0: Start parameters.
        jacobian: ``x -> J (m, n)``.
        pullback: ``(x, dF/dJ) -> dF/dx``, the gradient through the parametrisation.
        n: Number of columns of J.
        failures: Joints locked at once.
        betas: Rising smoothing parameters.
        maxiter: BFGS iterations per smoothing level.

    Returns:
        The parameters reached (the caller measures the exact index there).
    """
    subsets = locked_subsets(n, failures)
    keep = kept_columns(n, subsets)
    x = np.array(x0, dtype=float)
    for beta in betas:

        def negative(y: NDArray[np.float64], beta: float = beta) -> tuple[float, NDArray]:
            value, grad = smoothed_log_index(jacobian(y), keep, beta)
            if not np.isfinite(value):
                return 1e6, np.zeros_like(y)
            return -value, -pullback(y, grad)

        result = minimize(
            negative,
            x,
            jac=True,
            method="BFGS",
            options={"maxiter": maxiter, "gtol": 1e-12},
        )
        x = result.x
    return x


def exact_index(J: NDArray[np.float64], failures: int = 1) -> float:
    """``min_s sigma_m(J_s) / sigma_1(J)`` by one SVD per locked subset (brute force)."""
    m, n = J.shape
    keep = kept_columns(n, locked_subsets(n, failures))
    s = np.linalg.svd(J[:, keep].transpose(1, 0, 2), compute_uv=False)
    s1 = float(np.linalg.norm(J, 2))
    if s.shape[-1] < m or s1 == 0:
        return 0.0
    return float(s[:, m - 1].min() / s1)


def polish_exact_index(
    J: NDArray[np.float64], failures: int = 1, *, maxiter: int = 200
) -> NDArray[np.float64]:
    """Polish a design on the exact max-min: the smoothed search stops within the smoothing's
    bias of the optimum (about 5e-6 for ``design 2 5 --failures 2``); this step closes it.

    SLSQP maximises ``t`` subject to :math:`\\sigma_m(J_s) \\ge t` for every locked subset
    ``s`` and :math:`JJ^T = I` (so :math:`\\sigma_1(J) = 1`), with the analytic gradients of
    the module's docstring. The result is kept only if its exact index is higher.

    Args:
        J: A design ``(m, n)`` with orthonormal rows (the smoothed search's result).
        failures: Joints locked at once.
        maxiter: SLSQP iterations.

    Returns:
        The polished design, orthonormal rows (``J`` itself when nothing was gained).
    """
    m, n = J.shape
    keep = kept_columns(n, locked_subsets(n, failures))
    pairs = [(a, b) for a in range(m) for b in range(a, m)]

    def unpack(z: NDArray[np.float64]) -> NDArray[np.float64]:
        return z[:-1].reshape(m, n)

    def margins(z: NDArray[np.float64]) -> NDArray[np.float64]:
        s = np.linalg.svd(unpack(z)[:, keep].transpose(1, 0, 2), compute_uv=False)
        return np.asarray(s[:, m - 1] - z[-1])

    def margins_grad(z: NDArray[np.float64]) -> NDArray[np.float64]:
        U, _, Vt = np.linalg.svd(unpack(z)[:, keep].transpose(1, 0, 2), full_matrices=False)
        out = np.zeros((len(keep), m * n + 1))
        for i, cols in enumerate(keep):
            grad = np.zeros((m, n))
            grad[:, cols] = np.outer(U[i, :, m - 1], Vt[i, m - 1, :])
            out[i, :-1] = grad.ravel()
        out[:, -1] = -1.0
        return out

    def rows(z: NDArray[np.float64]) -> NDArray[np.float64]:
        G = unpack(z) @ unpack(z).T - np.eye(m)
        return np.array([G[a, b] for a, b in pairs])

    def rows_grad(z: NDArray[np.float64]) -> NDArray[np.float64]:
        A = unpack(z)
        out = np.zeros((len(pairs), m * n + 1))
        for i, (a, b) in enumerate(pairs):
            grad = np.zeros((m, n))
            grad[a] += A[b]
            grad[b] += A[a]
            out[i, :-1] = grad.ravel()
        return out

    start = exact_index(J, failures)
    z0 = np.append(J.ravel(), start)
    result = minimize(
        lambda z: -z[-1],
        z0,
        jac=lambda z: np.append(np.zeros(m * n), -1.0),
        method="SLSQP",
        constraints=(
            {"type": "ineq", "fun": margins, "jac": margins_grad},
            {"type": "eq", "fun": rows, "jac": rows_grad},
        ),
        options={"maxiter": maxiter, "ftol": 1e-15},
    )
    A = unpack(result.x)
    if not np.all(np.isfinite(A)) or np.linalg.matrix_rank(A) < m:
        return J
    U, _, Vt = np.linalg.svd(A, full_matrices=False)
    polished = U @ Vt  # the nearest matrix with orthonormal rows (SLSQP meets J J^T = I
    # only to its tolerance)
    return polished if exact_index(polished, failures) > start else J
