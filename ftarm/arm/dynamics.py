"""The arm's joint-space dynamics at rest: its inertia matrix (CRBA) and generalized gravity
(RNEA), over the arm's joints with every other joint of the description held.

The free-swinging failure mode (:mod:`ftarm.failure.modes`) and its search objective
(:class:`ftarm.search.objectives.FreeSwinging`) need them.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.exceptions import ModelError

__all__ = [
    "check_inertias",
    "column_scales",
    "gravity_torques",
    "inertia_matrices",
    "inertia_matrix",
]

#: A joint whose own inertia ``M[f, f]`` is below this share of ``trace(M)`` moves no inertia.
INERTIA_RTOL = 1e-12


def inertia_matrix(arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
    """The joint-space inertia matrix over the arm's joints (CRBA), ``(n, n)`` [kg m², ...]."""
    return inertia_matrices(arm, np.asarray(arm.check_q(q, within_limits=False))[None])[0]


def inertia_matrices(arm: Arm, Q: ArrayLike) -> NDArray[np.float64]:
    """The inertia matrices of a batch of configurations ``(N, n)``, shape ``(N, n, n)``.

    One Pinocchio CRBA call per pose (about 10 us for a 7-joint arm, plus the conversion of
    the configuration), on one ``Data`` for the batch.
    """
    model = arm.kin.model
    data = model.createData()
    Qa = np.asarray(Q, dtype=float)
    out = np.empty((len(Qa), arm.n, arm.n))
    for k, q in enumerate(Qa):
        out[k] = pin.crba(model, data, arm.to_pinocchio(q))
    # CRBA fills the upper triangle
    upper = np.triu(out)
    return upper + np.swapaxes(np.triu(out, 1), -1, -2)


def gravity_torques(arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
    """The generalized gravity over the arm's joints (RNEA at rest), ``(n,)`` [N m or N]."""
    model = arm.kin.model
    qp = arm.to_pinocchio(arm.check_q(q, within_limits=False))
    return np.array(pin.computeGeneralizedGravity(model, model.createData(), qp), dtype=float)


def check_inertias(arm: Arm, M: ArrayLike) -> None:
    """Check that every joint moves some inertia in ``M`` ``(n, n)``.

    Raises:
        ModelError: naming the first joint whose links have no mass in the description.
    """
    Mv = np.asarray(M, dtype=float)
    floor = INERTIA_RTOL * max(float(np.trace(Mv)), math.ulp(1.0))
    for f, name in enumerate(arm.joint_names):
        if not Mv[f, f] > floor:
            raise ModelError(
                f"joint {name!r} moves no inertia in the description (its links have no "
                "<inertial> mass): a free-swinging failure needs the URDF's inertias; use "
                "--failure locked or slow:ALPHA"
            )


def column_scales(arm: Arm) -> NDArray[np.float64]:
    """What each column of the arm's unitless task Jacobian is times the physical one, ``(n,)``:
    ``L`` for a prismatic joint, 1 for a revolute one (:meth:`ftarm.arm.tasks.TaskSpace.apply`);
    :func:`ftarm.measures.free_swinging.scaled_inertia` turns M into those coordinates."""
    return np.where(arm.kin.prismatic, arm.task.length, 1.0)
