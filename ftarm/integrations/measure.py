r"""The measure the IK integrations raise: a smooth lower bound of the worst case.

The worst case is :math:`w = \min_f {}^f\sigma_m` (joint f locked, :mod:`ftarm.measures`), in
the task space of :mod:`ftarm.arm.tasks` (linear rows divided by ``L``). It is not smooth
where the critical joint changes, which is where a motion that raises it sits. The
integrations raise instead the soft minimum of :math:`h_f = \log {}^f\sigma_m^2` of ftarm's
smoothed objective (:mod:`ftarm.measures.maxmin`, its first term, :math:`\beta = 30`),

.. math::  s = \exp\Big(-\tfrac{1}{2\beta}\log\sum_f e^{-\beta h_f}\Big)
             = \Big(\sum_f {}^f\sigma_m^{-2\beta}\Big)^{-1/2\beta},

which is smooth, in the task's units, and a lower bound: :math:`w\,S^{-1/2\beta} \le s \le w`
(within 3.3 % for the 7 joints of a Panda). Without the index's :math:`\sigma_1` term it
raises the worst case itself, not only its share of the largest singular value. Its gradient
is :math:`\partial s/\partial q = \sum_f (s / {}^f\sigma_m)^{2\beta+1}\,
\partial\,{}^f\sigma_m/\partial q`, with ftarm's analytic
:func:`~ftarm.measures.gradients.locked_sigma_gradients` and the chain's Jacobian derivatives
(:func:`~ftarm.measures.kinematics.spatial_jacobian_derivatives`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.tasks import TaskSpace
from ftarm.measures.gradients import locked_sigma_gradients
from ftarm.measures.kinematics import spatial_jacobian_derivatives
from ftarm.measures.locked import fault_tolerance
from ftarm.measures.maxmin import BETAS

#: The smoothing :math:`\beta` [1/log unit]: the first level of ftarm's continuation.
SMOOTHING = BETAS[0]


@dataclass(frozen=True)
class SmoothedWorstCase:
    """The smoothed worst case at one pose, and its gradient.

    Attributes:
        value: The smooth lower bound ``s`` of the worst case (the task's units, unitless).
        worst_case: The worst case ``w`` itself, ``s <= w``.
        locked: Each joint's locked dexterity ``(n,)``.
        gradient: ``ds/dq`` per arm joint ``(n,)`` [per rad or m].
    """

    value: float
    worst_case: float
    locked: NDArray[np.float64]
    gradient: NDArray[np.float64]


def smoothed_worst_case(
    spatial: NDArray[np.float64],
    prismatic: NDArray[np.bool_],
    task: TaskSpace,
    beta: float = SMOOTHING,
) -> SmoothedWorstCase:
    """The smoothed worst case of a serial chain from its spatial Jacobian.

    Args:
        spatial: The tip's Jacobian ``(6, n)`` in world axes at the tip point (Pinocchio's
            ``LOCAL_WORLD_ALIGNED``, MuJoCo's ``mj_jacSite``), columns in chain order.
        prismatic: Which of the ``n`` joints are prismatic.
        task: The task space (its rows and its length ``L``).
        beta: The smoothing :math:`\\beta` [1/log unit].

    Returns:
        The :class:`SmoothedWorstCase` (value and gradient 0 where a locked Jacobian is
        singular: the measure has no gradient there).
    """
    J = task.apply(spatial, prismatic)
    dJ = task.apply(spatial_jacobian_derivatives(spatial), prismatic)
    ft = fault_tolerance(J)
    sigma = np.asarray(ft.locked_sigma_min, dtype=float)
    low = float(sigma.min())
    n = spatial.shape[1]
    if not low > 0:
        return SmoothedWorstCase(0.0, max(low, 0.0), sigma, np.zeros(n))
    grads = locked_sigma_gradients(J, dJ, ft)  # (n, n): row f is d sigma_f / dq
    p = 2.0 * beta
    a = -p * np.log(sigma)
    amax = float(a.max())
    log_s = -(amax + math.log(float(np.exp(a - amax).sum()))) / p
    weights = np.exp((p + 1.0) * (log_s - np.log(sigma)))
    return SmoothedWorstCase(math.exp(log_s), low, sigma, np.asarray(weights @ grads))
