r"""Analytic gradients of the fault-tolerance measures with respect to the joints.

For a simple singular value :math:`\sigma` of a matrix :math:`A(q)` with singular vectors
:math:`u, v`, :math:`\partial\sigma/\partial q_j = u^T (\partial A/\partial q_j) v`. The
locked Jacobian :math:`{}^fJ` is :math:`J` without column f, so its derivative is that of
:math:`J` without column f, and :math:`v = {}^fJ^T u / {}^f\sigma_m`. Where a singular value is
repeated or zero the measure is not differentiable; the formulas then give one element of its
generalised gradient, which is what the epigraph search needs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ftarm.measures.locked import FaultTolerance


def locked_sigma_gradients(
    J: NDArray[np.float64], dJ: NDArray[np.float64], ft: FaultTolerance
) -> NDArray[np.float64]:
    """Gradient of each subset's locked dexterity, shape ``(S, n)``.

    Args:
        J: Task Jacobian ``(m, n)``.
        dJ: Its derivatives, ``dJ[j] = dJ/dq_j``, shape ``(n, m, n)``.
        ft: ``fault_tolerance(J, k)`` (unbatched, with its directions).

    Returns:
        ``G[s, j] = d locked_sigma_min[s] / d q_j``.

    Raises:
        InvalidInputError: when ``ft`` was measured with ``directions=False``.
    """
    n = J.shape[1]
    U = ft.directions  # (S, m), unit
    mask = np.ones((len(ft.subsets), n))
    for s, sub in enumerate(ft.subsets):
        mask[s, list(sub)] = 0.0
    V = (U @ J) * mask  # (S, n): fJ^T u embedded, equals sigma * v
    sig = ft.locked_sigma_min
    safe = np.where(sig > 0, sig, 1.0)
    V = np.where(sig[:, None] > 0, V / safe[:, None], 0.0)
    return np.einsum("sa,jab,sb->sj", U, dJ, V)


def sigma_max_gradient(J: NDArray[np.float64], dJ: NDArray[np.float64]) -> NDArray[np.float64]:
    """Gradient of the largest singular value of J, shape ``(n,)``."""
    U, _, Vt = np.linalg.svd(J)
    return np.einsum("a,jab,b->j", U[:, 0], dJ, Vt[0])


def relative_manipulability_gradients(
    J: NDArray[np.float64], dJ: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Relative manipulability :math:`\sqrt{N_f}` of each joint and its gradient.

    With :math:`P = J^+J`, :math:`dP = J^+ dJ (I - P) + ((I - P) dJ^T J^{+T})`, so
    :math:`dN_f = -2 [J^+ dJ (I - P)]_{ff}`.

    Returns:
        ``(values (n,), gradients (n, n))`` with ``gradients[f, j] = d sqrt(N_f) / d q_j``.
    """
    m = J.shape[0]
    _, _, Vt = np.linalg.svd(J, full_matrices=True)
    null = Vt[m:]
    N = np.sum(null**2, axis=0)
    pinv = np.linalg.pinv(J)  # (n, m)
    IP = null.T @ null  # I - P
    # dN[j, f] = -2 sum_a pinv[f, a] (dJ_j @ IP)[a, f]
    dN = -2.0 * np.einsum("fa,jab,bf->jf", pinv, dJ, IP)
    root = np.sqrt(N)
    safe = np.where(root > 0, root, 1.0)
    grad = np.where(root[None, :] > 0, dN / (2.0 * safe[None, :]), 0.0).T
    return root, grad
