r"""Batched kernel: the smallest singular value of J with one column removed, for every column.

With the SVD :math:`J = U\Sigma V^T` and :math:`w = V_1^T e_f` (the first m entries of row f
of V), locking joint f is the rank-one downdate
:math:`U^T\,{}^fJ\,{}^fJ^T U = \Sigma^2 - zz^T`, :math:`z = \Sigma w`. Its eigenvalues
:math:`\lambda` are the roots of the secular equation
:math:`1 = \sum_i \sigma_i^2 w_i^2 / (\sigma_i^2 - \lambda)`, which, using
:math:`\sum_i w_i^2 = 1 - N_f`, is

.. math::  H(\lambda) = \frac{N_f}{A(\lambda)} - \lambda = 0, \qquad
           A(\lambda) = \sum_i \frac{w_i^2}{\sigma_i^2 - \lambda}.

Written this way every input is accurate in a relative sense: :math:`N_f` comes from the
null-space rows of V (never as ``1 - R_f``), so a tiny :math:`{}^f\sigma_m` is found to full
relative accuracy rather than to :math:`\sqrt{\epsilon}`. :math:`1/A` is the parallel sum of
the affine functions :math:`(\sigma_i^2-\lambda)/w_i^2` and hence concave, so :math:`H` is
concave and decreasing on :math:`[0, \sigma_m^2)`; Newton's method started to the right of the
root then decreases monotonically to it with no safeguard needed. The start
:math:`\lambda_0 = \min_i \sigma_i^2 N_f / (N_f + w_i^2)` is to the right of the root
(there :math:`1/A \le (\sigma_i^2 - \lambda_0)/w_i^2`, so :math:`H(\lambda_0) \le 0`).

The eigenvector is :math:`y_i \propto \sigma_i w_i / (\sigma_i^2 - \lambda)`, and ``U y`` is
the task-space direction that loses most.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

_EPS = float(np.finfo(float).eps)
_MAX_ITER = 60


def locked_sigma_min_single(
    U: NDArray[np.float64], s: NDArray[np.float64], Vt: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Smallest singular value of J minus each column, from one full SVD of J.

    Args:
        U: Output singular vectors, shape (B, m, m).
        s: Singular values, largest first, shape (B, m); requires n > m.
        Vt: Transposed input singular vectors, shape (B, n, n) (``full_matrices=True``).

    Returns:
        ``(values (B, n), directions (B, n, m))``: the m-th singular value of J without
        column f and its unit output singular vector (sign not fixed). Results are only
        meaningful where J has full row rank; the caller masks the rest.
    """
    m = s.shape[1]
    d = (s**2)[:, None, :]  # (B, 1, m)
    W = np.swapaxes(Vt[:, :m, :], 1, 2)  # (B, n, m): row f is w_f
    w2 = W**2
    N = np.sum(Vt[:, m:, :] ** 2, axis=1)  # (B, n), accurate even when tiny

    denom0 = N[..., None] + w2
    start = np.where(denom0 > 0, d * N[..., None] / np.where(denom0 > 0, denom0, 1.0), 0.0)
    lam0 = np.min(start, axis=-1)
    lam = lam0.copy()
    active = np.ones(lam.shape, dtype=bool)
    for _ in range(_MAX_ITER):
        den = d - lam[..., None]
        valid = (w2 > 0) & (den > 0)
        safe = np.where(valid, den, 1.0)
        t = np.where(valid, w2 / safe, 0.0)
        A = np.sum(t, axis=-1)
        A1 = np.sum(t / safe, axis=-1)
        ok = A > 0
        A_safe = np.where(ok, A, 1.0)
        H = N / A_safe - lam
        dH = -N * A1 / A_safe**2 - 1.0
        step = np.where(ok & active, H / dH, 0.0)
        # Newton from the right only moves left; a positive step is rounding at the root.
        new = np.clip(lam - np.maximum(step, 0.0), 0.0, lam0)
        active &= np.abs(new - lam) > 2.0 * _EPS * np.maximum(new, _EPS * d[..., 0])
        lam = new
        if not active.any():
            break

    values = np.sqrt(lam)

    den = d - lam[..., None]
    # A pole counts as hit only within rounding of that pole itself, not of sigma_1^2: a tiny
    # sigma_m^2 - lambda is still an accurate difference and carries the direction.
    tiny = 4.0 * _EPS * d
    sw = np.sqrt(d) * W
    near = den <= tiny
    # At a pole the eigenvector lives on the tied singular directions with weight sigma_i w_i;
    # with no weight there (an exact deflation) it is the pole's own direction.
    y_near = np.where(near, sw, 0.0)
    norm_near = np.linalg.norm(y_near, axis=-1, keepdims=True)
    one_hot = np.zeros_like(y_near)
    np.put_along_axis(one_hot, np.argmin(den, axis=-1)[..., None], 1.0, axis=-1)
    y_far = np.where(near, 0.0, sw / np.where(near, 1.0, den))
    norm_far = np.linalg.norm(y_far, axis=-1, keepdims=True)
    any_near = near.any(axis=-1, keepdims=True)
    y = np.where(
        any_near,
        np.where(norm_near > 0, y_near / np.where(norm_near > 0, norm_near, 1.0), one_hot),
        np.where(norm_far > 0, y_far / np.where(norm_far > 0, norm_far, 1.0), one_hot),
    )
    directions = np.einsum("bij,bfj->bfi", U, y)
    return values, directions
