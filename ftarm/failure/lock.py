"""A locked-joint URDF for other tools: the failed arm as a planner or simulator sees it.

The joint becomes ``fixed`` and its motion at the locked value is folded into its origin
(``origin @ motion(value)``), so every link keeps its place. Joints that ``<mimic>`` the
locked joint are frozen the same way (their value follows the mimic law). The file is read
with the same safety checks as every URDF (:func:`ftarm.description.urdf.read_urdf`), its mesh
files written as the absolute paths ftarm found (so it loads from any folder), and written
atomically, pretty-printed, with yourdfpy.
"""

from __future__ import annotations

import io
import math
import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.arm import Arm
from ftarm.description.meshes import absolute_meshes
from ftarm.exceptions import InvalidInputError, JointNotFoundError, ModelError, suggest
from ftarm.io.files import atomic_write, check_writable


def joint_motion(kind: str, axis: NDArray[np.float64], value: float) -> NDArray[np.float64]:
    """Homogeneous transform of a URDF joint's motion at ``value`` [rad or m].

    Args:
        kind: ``"revolute"``, ``"continuous"`` or ``"prismatic"``.
        axis: Joint axis in the joint frame (normalised here).
        value: Joint value.

    Returns:
        The 4 x 4 transform.
    """
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    T = np.eye(4)
    if kind == "prismatic":
        T[:3, 3] = a * value
        return T
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    T[:3, :3] = np.eye(3) + math.sin(value) * K + (1 - math.cos(value)) * (K @ K)
    return T


def locked_urdf(arm: Arm, joint: str, value: float, *, within_limits: bool = True) -> str:
    """URDF text of ``arm``'s file with ``joint`` fixed at ``value``.

    Args:
        arm: The arm (its URDF file is edited, all of it, not only the arm's chain).
        joint: One of the arm's joints.
        value: The locked value [rad or m].
        within_limits: Refuse a value outside the joint's limits.

    Returns:
        The new URDF as text.

    Raises:
        JointNotFoundError: if ``joint`` is not an arm joint.
        InvalidInputError: if ``value`` is outside the joint's limits or not finite.
    """
    import yourdfpy
    from lxml import etree

    if joint not in arm.joint_names:
        raise JointNotFoundError(
            f"{joint!r} is not a joint of {arm.name}; {suggest(joint, arm.joint_names)}"
        )
    i = arm.joint_names.index(joint)
    if not math.isfinite(value):
        raise InvalidInputError(f"`value` must be a finite number, got {value}", parameter="value")
    q = arm.pose("middle")
    q[i] = value
    arm.check_q(q, within_limits=within_limits)
    kin = arm.kin
    if kin.xml is None:
        raise ModelError(
            f"{arm.name} was not loaded from a URDF or xacro file ({arm.kin.format}); "
            "a locked URDF can only be written from one"
        )
    xml = absolute_meshes(
        kin.xml,
        base=kin.urdf.parent if kin.urdf is not None else Path.cwd(),
        package_dirs=kin.package_dirs,
        packages=kin.packages,
    )
    urdf = yourdfpy.URDF.load(
        io.BytesIO(xml.encode("utf-8")),
        build_scene_graph=False,
        load_meshes=False,
        load_collision_meshes=False,
        filename_handler=lambda name: name,
    )
    by_name = {j.name: j for j in urdf.robot.joints}
    frozen = {joint: value}
    for other in urdf.robot.joints:
        if other.mimic is not None and other.mimic.joint == joint:
            frozen[other.name] = (other.mimic.multiplier or 1.0) * value + (
                other.mimic.offset or 0.0
            )
    for name, v in frozen.items():
        j = by_name[name]
        origin = np.eye(4) if j.origin is None else np.asarray(j.origin)
        axis = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis)
        j.origin = origin @ joint_motion(j.type, axis, v)
        j.type = "fixed"
        j.axis = None
        j.limit = None
        j.mimic = None
        j.dynamics = None
        j.safety_controller = None
        j.calibration = None
    # yourdfpy's write_xml_string drops its keyword arguments, so lxml is called here.
    out = etree.tostring(
        urdf.write_xml(), xml_declaration=True, pretty_print=True, encoding="utf-8"
    )
    return out.decode("utf-8") if isinstance(out, bytes) else str(out)


def write_locked_urdf(
    arm: Arm,
    joint: str,
    value: float,
    out: str | os.PathLike[str],
    *,
    force: bool = False,
    within_limits: bool = True,
) -> Path:
    """Write :func:`locked_urdf` to ``out`` atomically.

    Each mesh ftarm finds is written as the absolute path it found
    (:func:`ftarm.description.meshes.absolute_meshes`), so the file loads from any folder;
    showing its meshes from another folder needs that folder named (``package_dirs``), as
    ftarm reads meshes only inside the folders the user named.

    Raises:
        OutputError: if ``out`` exists (unless ``force``) or cannot be written.
    """
    check_writable(out, force=force)
    text = locked_urdf(arm, joint, value, within_limits=within_limits)
    return atomic_write(out, text, force=force)
