"""The arm as the viewer sees it: joints by name or number, the whole URDF's q, the reach.

Pure maths on an :class:`ftarm.arm.arm.Arm` (no meshcat): the scenes use these to pick the
locked joint, to pose the full URDF (fingers and all) and to size what they draw.
"""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.exceptions import JointNotFoundError, suggest


def joint_index(arm: Arm, joint: str | int) -> int:
    """Index (0-based) of an arm joint given by name or by 0-based index.

    Indices count as everywhere in the library (``FaultTolerance.critical_joint``,
    ``arm.joint_names``): ``0`` is the joint nearest the root. The command line's 1-based
    numbers (``--lock 1``) are turned into names before they reach the library.

    Raises:
        JointNotFoundError: for a name that is not an arm joint, or an index outside
            ``0 .. n - 1``, listing the arm's joints.
    """
    if isinstance(joint, np.ndarray) and joint.shape == () and joint.dtype.kind in "iu":
        joint = int(joint)  # ``FaultTolerance.critical_joint`` of one pose
    if isinstance(joint, (int, np.integer)) and not isinstance(joint, bool):
        if 0 <= joint < arm.n:
            return int(joint)
        raise JointNotFoundError(
            f"{arm.name} has joint indices 0 to {arm.n - 1}, not {joint}: "
            f"{', '.join(arm.joint_names)}"
        )
    name = str(joint)
    if name in arm.joint_names:
        return arm.joint_names.index(name)
    raise JointNotFoundError(
        f"{name!r} is not a joint of {arm.name}; "
        f"{suggest(name, arm.joint_names, limit=len(arm.joint_names))}"
    )


def joint_by_number(arm: Arm, text: str) -> str:
    """The name of an arm joint given as the command line gives it: a name, or a 1-based
    number (``1`` is the joint nearest the root).

    Raises:
        JointNotFoundError: for an unknown name or a number outside ``1 .. n``.
    """
    if text.isascii() and text.isdigit():  # not '²' or '٣': str.isdigit accepts those too
        number = int(text)
        if 1 <= number <= arm.n:
            return arm.joint_names[number - 1]
        raise JointNotFoundError(
            f"{arm.name} has joints 1 to {arm.n}, not {number}: {', '.join(arm.joint_names)}"
        )
    return arm.joint_names[joint_index(arm, text)]


def full_configuration(arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
    """The configuration of the whole URDF (``arm.kin.full_model``) with the arm at ``q``.

    The locked (non-arm) joints keep their values from ``arm.kin.full_q``; each arm joint is
    written at its ``idx_q``, as ``(cos, sin)`` for continuous joints.

    Args:
        q: One value per arm joint [rad or m].

    Returns:
        Pinocchio configuration of ``full_model``, ``(full_model.nq,)``.
    """
    qv = np.asarray(q, dtype=float)
    model = arm.kin.full_model
    out = np.array(arm.kin.full_q, dtype=float, copy=True)
    for name, value in zip(arm.joint_names, qv, strict=True):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 1:
            out[joint.idx_q] = value
        else:
            out[joint.idx_q] = math.cos(value)
            out[joint.idx_q + 1] = math.sin(value)
    return out


def reach(arm: Arm, q: ArrayLike) -> float:
    """Length [m] of the chain of joint origins from the first arm joint to the tip at ``q``."""
    model = arm.kin.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, arm.to_pinocchio(np.asarray(q, dtype=float)))
    points = [np.array(data.oMi[j].translation) for j in range(1, model.njoints)]
    points.append(arm.tip_pose(q)[1])
    total = float(sum(np.linalg.norm(b - a) for a, b in pairwise(points)))
    return total if total > 0 else arm.length
