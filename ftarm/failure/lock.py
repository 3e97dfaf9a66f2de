"""A locked-joint URDF for other tools: the failed arm as a planner or simulator sees it.

The joint becomes ``fixed`` and its motion at the locked value is folded into its origin
(``origin @ motion(value)``), so every link keeps its place. Joints that ``<mimic>`` the
locked joint are frozen the same way (their value follows the mimic law). The file is read
with the same safety checks as every URDF (:func:`ftarm.description.urdf.read_urdf`), its mesh
files written as the absolute paths ftarm found (so it loads from any folder), and written
atomically, pretty-printed. Only the locked joints change: every other element (transmissions
and their ``mechanicalReduction``, ``<gazebo>`` blocks, unknown elements) is kept as it was.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.arm import Arm
from ftarm.description.meshes import absolute_meshes
from ftarm.description.sources import ENVIRONMENT_NOTE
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
    text = _locked_xml(xml, joint, value)
    copied = [n for n in arm.notes if ENVIRONMENT_NOTE in n]
    if copied:  # name what came from the environment, in the file that carries it
        head, _, body = text.partition("\n")
        notes = "".join(f"<!-- ftarm: {n.replace('--', '- -')} -->\n" for n in copied)
        text = f"{head}\n{notes}{body}"
    return text


#: Children of a joint that a fixed joint does not have.
_MOVING_ONLY = ("axis", "limit", "mimic", "dynamics", "safety_controller", "calibration")


def _origin(element: Any) -> NDArray[np.float64]:
    """The 4 x 4 transform of a joint's ``<origin>`` (identity when there is none)."""
    import pinocchio as pin

    T = np.eye(4)
    origin = element.find("origin")
    if origin is None:
        return T
    xyz = [float(v) for v in (origin.get("xyz") or "0 0 0").split()]
    rpy = [float(v) for v in (origin.get("rpy") or "0 0 0").split()]
    T[:3, :3] = pin.rpy.rpyToMatrix(*rpy)
    T[:3, 3] = xyz
    return T


def _set_origin(element: Any, T: NDArray[np.float64]) -> None:
    """Write ``T`` as the joint's ``<origin xyz rpy>`` (the first child, as URDFs have it)."""
    import pinocchio as pin
    from lxml import etree

    origin = element.find("origin")
    if origin is None:
        origin = etree.Element("origin")
        element.insert(0, origin)
    rpy = pin.rpy.matrixToRpy(T[:3, :3])
    origin.set("xyz", " ".join(f"{float(v):.17g}" for v in T[:3, 3]))
    origin.set("rpy", " ".join(f"{float(v):.17g}" for v in rpy))


def _frozen_values(joints: dict[str, Any], joint: str, value: float) -> dict[str, float]:
    """The locked joint's value and that of every joint that mimics it (the mimic law,
    ``multiplier * value + offset``, with URDF's defaults 1 and 0: a multiplier of 0
    freezes the follower at its offset)."""
    frozen = {joint: value}
    for name, element in joints.items():
        mimic = element.find("mimic")
        if mimic is not None and mimic.get("joint") == joint and name != joint:
            multiplier = float(mimic.get("multiplier") or 1.0)
            offset = float(mimic.get("offset") or 0.0)
            frozen[name] = multiplier * value + offset
    return frozen


def _locked_xml(xml: str, joint: str, value: float) -> str:
    """The URDF text with ``joint`` (and its mimic followers) fixed, everything else kept:
    transmissions (with their ``mechanicalReduction``), ``<gazebo>`` blocks and elements
    ftarm does not know are copied as they are."""
    from lxml import etree

    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_blank_text=True)
    root = etree.fromstring(xml.encode("utf-8"), parser=parser)
    joints = {str(j.get("name")): j for j in root.findall("joint")}
    for name, v in _frozen_values(joints, joint, value).items():
        element = joints[name]
        kind = str(element.get("type"))
        axis_element = element.find("axis")
        axis = [1.0, 0.0, 0.0]
        if axis_element is not None and axis_element.get("xyz"):
            axis = [float(a) for a in str(axis_element.get("xyz")).split()]
        T = _origin(element) @ joint_motion(kind, np.asarray(axis), v)
        _set_origin(element, T)
        element.set("type", "fixed")
        for tag in _MOVING_ONLY:
            for child in element.findall(tag):
                element.remove(child)
    out = etree.tostring(root, xml_declaration=True, pretty_print=True, encoding="utf-8")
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
