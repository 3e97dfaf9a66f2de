r"""What is left when a joint swings free: the acceleration-level Jacobian and its m-th singular
value, for batches.

Moved slowly from rest with joint ``f`` unpowered, the free joint follows the others through the
inertia coupling, :math:`\ddot q_f = -M_{ff}^{-1}(M_{fa}\ddot q_a + g_f)` (English and
Maciejewski, IJRR 2001), so the tip accelerates by :math:`\tilde J_f \ddot q_a` plus a drift,
with

.. math:: \tilde J_f = J_a - J_f M_{ff}^{-1} M_{fa}.

The maths works on plain arrays and knows nothing of robots: J and M must use the same joint
coordinates (for a task Jacobian whose columns are scaled by ``d``, the inertia
``diag(d) M diag(d)``: :func:`scaled_inertia`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.measures.locked import ZERO_RTOL

__all__ = ["free_swinging_jacobian", "free_swinging_sigma_min", "scaled_inertia"]


def free_swinging_jacobian(
    jacobian: ArrayLike, inertia: ArrayLike, joint: int
) -> NDArray[np.float64]:
    r"""The acceleration-level Jacobian left when joint ``f`` swings free.

    :math:`\tilde J_f = J_a - J_f M_{ff}^{-1} M_{fa}`: the columns of the other joints, each
    less what the free joint's reaction adds.

    Args:
        jacobian: J, shape ``(..., m, n)`` (any units).
        inertia: M, shape ``(..., n, n)``, symmetric with ``M[f, f] > 0``, in the joint
            coordinates of J's columns.
        joint: The free joint's index ``f``.

    Returns:
        Shape ``(..., m, n - 1)``, the columns in joint order without ``f``.
    """
    J = np.asarray(jacobian, dtype=float)
    M = np.asarray(inertia, dtype=float)
    others = [i for i in range(J.shape[-1]) if i != joint]
    coupling = M[..., joint, others] / M[..., joint, joint, None]  # (..., n - 1)
    return J[..., others] - J[..., :, joint, None] * coupling[..., None, :]


def free_swinging_sigma_min(jacobians: ArrayLike, inertias: ArrayLike) -> NDArray[np.float64]:
    r"""The m-th singular value of :math:`\tilde J_f` with each joint free in turn, for a batch.

    Args:
        jacobians: J, shape ``(..., m, n)``.
        inertias: M, shape ``(..., n, n)``, in the coordinates of J's columns.

    Returns:
        Shape ``(..., n)``: entry ``f`` is :math:`\sigma_m(\tilde J_f)` [units of J]; 0 where it
        is below ``ZERO_RTOL`` times :math:`\sigma_1(J)` (as the locked measures), or where
        ``n - 1 < m``, or where joint ``f`` moves no inertia.
    """
    J = np.asarray(jacobians, dtype=float)
    M = np.asarray(inertias, dtype=float)
    m, n = J.shape[-2:]
    out = np.zeros((*J.shape[:-2], n))
    if n - 1 < m or m == 0:
        return out
    s1 = np.linalg.norm(J, 2, axis=(-2, -1))
    moves = np.diagonal(M, axis1=-2, axis2=-1) > 0
    for f in range(n):
        Mf = M
        if not np.all(moves[..., f]):  # keep the division finite where f moves nothing
            Mf = M.copy()
            Mf[..., f, f] = np.where(moves[..., f], M[..., f, f], 1.0)
        s = np.linalg.svd(free_swinging_jacobian(J, Mf, f), compute_uv=False)[..., m - 1]
        out[..., f] = np.where((s > ZERO_RTOL * s1) & moves[..., f], s, 0.0)
    return out


def scaled_inertia(inertia: ArrayLike, scale: ArrayLike) -> NDArray[np.float64]:
    r"""The inertia in scaled joint coordinates: :math:`D M D`, ``D = diag(scale)``.

    A task Jacobian whose column ``i`` is the physical one times ``scale[i]`` (``L`` for a
    prismatic joint in ftarm's unitless Jacobians) moves joints :math:`\dot s = D^{-1}\dot q`;
    the kinetic energy :math:`\dot q^T M \dot q` is then :math:`\dot s^T D M D \dot s`.

    Args:
        inertia: M, shape ``(..., n, n)`` [kg m², kg m or kg].
        scale: The column scales ``(n,)``.
    """
    d = np.asarray(scale, dtype=float)
    return np.asarray(inertia, dtype=float) * d[:, None] * d[None, :]
