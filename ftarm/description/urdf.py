"""Reading URDF text safely, and checking it, before Pinocchio or yourdfpy see it.

A URDF is XML, and XML can declare entities that pull in other files
(``<!ENTITY x SYSTEM "file:///etc/passwd">``). URDFs never need a document type
declaration, so ftarm refuses any file that has one: nothing of another file can leak into
what ftarm prints or writes. The file is read with a size cap (a device or a huge sparse file
is refused before it is read) and parsed once here, so that every problem Pinocchio's parser
would report in several lines of its own, or not at all, gets one clear message naming the
joint or link: malformed XML, a root that is not ``<robot>``, nesting too deep, duplicate or
missing names, an unknown joint type, origins, axes, limits or mimic factors that are not
finite numbers, a zero axis, inverted limits, a revolute or prismatic joint without limits, a
mimic of a joint that does not exist, links that do not form one tree, a tree deeper than
Pinocchio's parser can follow, or no movable joint at all.
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ftarm.exceptions import ModelError
from ftarm.io.files import read_input

#: URDF joint types that move.
MOVABLE_TYPES = ("revolute", "continuous", "prismatic")

#: Every URDF joint type.
JOINT_TYPES = (*MOVABLE_TYPES, "fixed", "floating", "planar")

#: Largest URDF file ftarm reads [bytes]; real ones are well under 1 MiB.
MAX_URDF_BYTES = 64 * 2**20

#: Deepest element nesting accepted (URDFs nest about 6 deep; urdfdom gives up at 500).
MAX_XML_DEPTH = 100

#: Longest chain of joints accepted: Pinocchio's URDF parser recurses once per joint and
#: overflows the stack (a segmentation fault) a few thousand joints deep.
MAX_TREE_DEPTH = 1000

_DOCTYPE = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)


@dataclass(frozen=True)
class UrdfText:
    """A URDF file read and checked.

    Attributes:
        path: The file.
        xml: Its text.
        movable: Names of its movable joints, in file order.
        mimic: Names of movable joints that carry a ``<mimic>`` tag.
        limits: ``(lower, upper)`` of each revolute and prismatic joint [rad or m].
    """

    path: Path
    xml: str
    movable: tuple[str, ...]
    mimic: tuple[str, ...]
    limits: Mapping[str, tuple[float, float]]


def read_urdf(path: str | os.PathLike[str]) -> UrdfText:
    """Read and check a URDF file.

    Args:
        path: The URDF file.

    Returns:
        The checked text.

    Raises:
        ModelError: if the file is missing, unreadable, a folder or a device, over
            :data:`MAX_URDF_BYTES`, or fails a check of :func:`parse_urdf`.
    """
    file = Path(path)
    return parse_urdf(read_input(file, "URDF", max_bytes=MAX_URDF_BYTES, error=ModelError), file)


def parse_urdf(data: bytes, file: Path) -> UrdfText:
    """Check URDF text read from ``file`` (or expanded from it, for xacro).

    Raises:
        ModelError: as :func:`read_urdf`, for everything but reading the file.
    """
    if _DOCTYPE.search(data):
        raise ModelError(
            f"{file} declares a DOCTYPE or XML entities, which URDF does not use; ftarm refuses "
            "to read it (entities can pull other files in); remove the declaration"
        )
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ModelError(f"{file} is not well-formed XML ({exc}); fix the file") from None
    if root.tag != "robot":
        raise ModelError(f"{file} is not a URDF: its root element is <{root.tag}>, not <robot>")
    _check_depth(root, file)
    joints = root.findall("joint")
    if not joints:
        raise ModelError(f"{file} has no joints; ftarm needs an arm with movable joints")
    links = _link_names(root, file)
    limits: dict[str, tuple[float, float]] = {}
    names = _joint_names(joints, file)
    for joint, name in zip(joints, names, strict=True):
        bounds = _check_joint(joint, name, links, names, file)
        if bounds is not None:
            limits[name] = bounds
    _check_tree(joints, names, links, file)
    movable = tuple(n for j, n in zip(joints, names, strict=True) if j.get("type") in MOVABLE_TYPES)
    if not movable:
        raise ModelError(
            f"{file} has no movable joints (only fixed or floating ones); ftarm needs revolute, "
            "continuous or prismatic joints"
        )
    mimic = tuple(
        n
        for j, n in zip(joints, names, strict=True)
        if j.get("type") in MOVABLE_TYPES and j.find("mimic") is not None
    )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ModelError(f"{file} is not UTF-8 text") from None
    return UrdfText(path=file.resolve(), xml=text, movable=movable, mimic=mimic, limits=limits)


# --------------------------------------------------------------------------------------------
# The checks
# --------------------------------------------------------------------------------------------


def _check_depth(root: ET.Element, file: Path) -> None:
    stack: list[tuple[ET.Element, int]] = [(root, 1)]
    while stack:
        element, depth = stack.pop()
        if depth > MAX_XML_DEPTH:
            raise ModelError(
                f"{file} nests elements more than {MAX_XML_DEPTH} deep (at <{element.tag}>); a "
                "URDF nests about 6 deep: fix the file"
            )
        stack.extend((child, depth + 1) for child in element)


def _link_names(root: ET.Element, file: Path) -> set[str]:
    names: set[str] = set()
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise ModelError(f"{file} has a <link> without a name; give every link a name")
        if name in names:
            raise ModelError(f"{file} names two links {name!r}; link names must be unique")
        names.add(name)
    return names


def _joint_names(joints: list[ET.Element], file: Path) -> list[str]:
    names: list[str] = []
    for joint in joints:
        name = joint.get("name")
        if not name:
            raise ModelError(f"{file} has a <joint> without a name; give every joint a name")
        if name in names:
            raise ModelError(f"{file} names two joints {name!r}; joint names must be unique")
        names.append(name)
    return names


def _numbers(text: str | None, count: int, default: str, what: str, file: Path) -> list[float]:
    """``count`` finite numbers from an attribute (``default`` when it is missing)."""
    raw = default if text is None else text
    try:
        values = [float(v) for v in raw.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        want = "a finite number" if count == 1 else f"{count} finite numbers"
        raise ModelError(f"{file}: {what} must be {want}, got {raw!r}; fix the file")
    return values


def _link_of(joint: ET.Element, tag: str, name: str, links: set[str], file: Path) -> str:
    element = joint.find(tag)
    link = element.get("link") if element is not None else None
    if not link:
        raise ModelError(f"{file}: joint {name!r} has no <{tag} link=...>; give its {tag} link")
    if link not in links:
        raise ModelError(
            f"{file}: the {tag} link {link!r} of joint {name!r} is not a <link> of the file"
        )
    return link


def _check_axis(joint: ET.Element, name: str, file: Path) -> None:
    """A movable joint's axis: three finite numbers, not zero."""
    axis_element = joint.find("axis")
    raw = axis_element.get("xyz") if axis_element is not None else None
    axis = _numbers(raw, 3, "1 0 0", f"the axis of joint {name!r}", file)
    if math.hypot(*axis) < 1e-9:
        raise ModelError(
            f"{file}: joint {name!r} has a zero axis ({raw}); give its direction, such as '0 0 1'"
        )


def _check_mimic(mimic: ET.Element, name: str, names: list[str], file: Path) -> None:
    """A ``<mimic>``: another joint of the file, a finite multiplier and offset."""
    leader = mimic.get("joint")
    if not leader or leader not in names or leader == name:
        raise ModelError(
            f"{file}: joint {name!r} mimics {leader!r}, which is not another joint of the file"
        )
    _numbers(mimic.get("multiplier"), 1, "1", f"the mimic multiplier of joint {name!r}", file)
    _numbers(mimic.get("offset"), 1, "0", f"the mimic offset of joint {name!r}", file)


def _check_joint(
    joint: ET.Element, name: str, links: set[str], names: list[str], file: Path
) -> tuple[float, float] | None:
    """Check one joint; return the limits of a revolute or prismatic one."""
    kind = joint.get("type")
    if kind not in JOINT_TYPES:
        raise ModelError(
            f"{file}: joint {name!r} has type {kind!r}; URDF joint types are "
            f"{', '.join(JOINT_TYPES)}"
        )
    _link_of(joint, "parent", name, links, file)
    _link_of(joint, "child", name, links, file)
    origin = joint.find("origin")
    if origin is not None:
        _numbers(origin.get("xyz"), 3, "0 0 0", f"the origin xyz of joint {name!r}", file)
        _numbers(origin.get("rpy"), 3, "0 0 0", f"the origin rpy of joint {name!r}", file)
    if kind in (*MOVABLE_TYPES, "planar"):
        _check_axis(joint, name, file)
    mimic = joint.find("mimic")
    if mimic is not None:
        _check_mimic(mimic, name, names, file)
    limit = joint.find("limit")
    if kind not in ("revolute", "prismatic"):
        return None
    if limit is None:
        hint = " (or make it continuous)" if kind == "revolute" else ""
        raise ModelError(
            f"{file}: joint {name!r} is {kind} but has no <limit>; give its lower and upper "
            f"limits{hint}"
        )
    for attribute in ("effort", "velocity"):
        if limit.get(attribute) is None:
            raise ModelError(f"{file}: the <limit> of joint {name!r} has no {attribute}")
        _numbers(limit.get(attribute), 1, "0", f"the {attribute} limit of joint {name!r}", file)
    (lower,) = _numbers(limit.get("lower"), 1, "0", f"the lower limit of joint {name!r}", file)
    (upper,) = _numbers(limit.get("upper"), 1, "0", f"the upper limit of joint {name!r}", file)
    if lower > upper:
        raise ModelError(
            f"{file}: joint {name!r} has its lower limit {lower:g} above its upper limit "
            f"{upper:g}; swap them"
        )
    return lower, upper


def _check_tree(joints: list[ET.Element], names: list[str], links: set[str], file: Path) -> None:
    """The links form one tree: one root, one parent per link, no cycle, not too deep."""
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for joint, name in zip(joints, names, strict=True):
        parent = _attr(joint, "parent")
        child = _attr(joint, "child")
        if child in parent_of:
            raise ModelError(
                f"{file}: link {child!r} is the child of two joints ({parent_of[child]!r} and "
                f"{name!r}); a link has one parent joint"
            )
        parent_of[child] = name
        children.setdefault(parent, []).append(child)
    roots = sorted(links - set(parent_of))
    if not roots:
        raise ModelError(f"{file}: its joints form a cycle (every link has a parent)")
    if len(roots) > 1:
        shown = ", ".join(roots[:6]) + (", ..." if len(roots) > 6 else "")
        raise ModelError(
            f"{file} has {len(roots)} root links ({shown}); a URDF is one tree: join them with "
            "joints or remove the loose links"
        )
    depth: dict[str, int] = {roots[0]: 0}
    stack = [roots[0]]
    while stack:
        link = stack.pop()
        for child in children.get(link, []):
            depth[child] = depth[link] + 1
            if depth[child] > MAX_TREE_DEPTH:
                raise ModelError(
                    f"{file} has a chain of more than {MAX_TREE_DEPTH} joints; Pinocchio's "
                    f"URDF parser cannot follow one that deep"
                )
            stack.append(child)
    if len(depth) < len(links):
        loose = sorted(links - set(depth))[:6]
        raise ModelError(
            f"{file}: links {', '.join(loose)} are not below the root {roots[0]!r}: their "
            "joints form a cycle"
        )


def _attr(joint: ET.Element, tag: str) -> str:
    element: Any = joint.find(tag)
    return str(element.get("link"))
