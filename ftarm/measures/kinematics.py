r"""Derivatives of a serial chain's Jacobian with respect to its joints, from the Jacobian itself.

For a serial chain in ``LOCAL_WORLD_ALIGNED`` (tip point, world axes), column k is
:math:`c_k = (v_k, \omega_k)`, with :math:`v_k = \omega_k \times (p - p_k)` for a revolute
joint and :math:`(a_k, 0)` for a prismatic one. Moving joint j rotates (revolute, axis
:math:`\omega_j`) or translates (prismatic) everything after it, so

.. math::
    \frac{\partial c_k}{\partial q_j} =
    \begin{cases}
      (\omega_j \times v_k,\ \omega_j \times \omega_k) & j \le k \\
      (\omega_k \times v_j,\ 0) & j > k
    \end{cases}

(:math:`\omega_j = 0` for a prismatic joint j). This is the Jacobian's time variation of
Pinocchio (``getFrameJacobianTimeVariation`` with a unit joint velocity), computed for all j
at once; ``tests/measures/test_kinematics.py`` checks it against Pinocchio and finite differences.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cross product along the last axis (faster than ``np.cross`` on small stacks)."""
    return np.stack(
        (
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ),
        axis=-1,
    )


def spatial_jacobian_derivatives(J: NDArray[np.float64]) -> NDArray[np.float64]:
    """All partial derivatives of a serial chain's spatial Jacobian.

    Args:
        J: Spatial Jacobian(s) in ``LOCAL_WORLD_ALIGNED``, shape ``(..., 6, n)``, columns in
            chain order (joint j moves every joint k > j).

    Returns:
        ``dJ`` of shape ``(..., n, 6, n)`` with ``dJ[..., j, :, k] = d column k / d q_j``
        ([m/s] and [rad/s] per unit joint velocity, per rad or m of joint j).
    """
    v = np.swapaxes(J[..., :3, :], -1, -2)  # (..., n, 3)
    w = np.swapaxes(J[..., 3:, :], -1, -2)
    n = J.shape[-1]
    wj = w[..., :, None, :]  # joint j along axis -3
    vk = v[..., None, :, :]  # column k along axis -2
    wk = w[..., None, :, :]
    vj = v[..., :, None, :]
    upper = np.triu(np.ones((n, n), dtype=bool))[..., None]  # j <= k
    dv = np.where(upper, _cross(wj, vk), _cross(wk, vj))
    dw = np.where(upper, _cross(wj, wk), 0.0)
    # (..., j, k, 3) -> (..., j, 3, k)
    return np.concatenate((np.swapaxes(dv, -1, -2), np.swapaxes(dw, -1, -2)), axis=-2)
