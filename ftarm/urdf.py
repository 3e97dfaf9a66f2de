"""Reading URDF text safely, before Pinocchio or yourdfpy see it.

A URDF is XML, and XML can declare entities that pull in other files
(``<!ENTITY x SYSTEM "file:///etc/passwd">``). URDFs never need a document type
declaration, so ftarm refuses any file that has one: nothing of another file can leak into
what ftarm prints or writes. The file is also parsed once here so that malformed XML, a root
that is not ``<robot>``, or a robot without movable joints gets a clear message.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from ftarm.exceptions import ModelError

#: URDF joint types that move.
MOVABLE_TYPES = ("revolute", "continuous", "prismatic")

_DOCTYPE = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)


@dataclass(frozen=True)
class UrdfText:
    """A URDF file read and checked.

    Attributes:
        path: The file.
        xml: Its text.
        movable: Names of its movable joints, in file order.
        mimic: Names of movable joints that carry a ``<mimic>`` tag.
    """

    path: Path
    xml: str
    movable: tuple[str, ...]
    mimic: tuple[str, ...]


def read_urdf(path: str | os.PathLike[str]) -> UrdfText:
    """Read and check a URDF file.

    Args:
        path: The URDF file.

    Returns:
        The checked text.

    Raises:
        ModelError: if the file is missing or unreadable, is not well-formed XML, declares a
            DOCTYPE or entities, has no ``<robot>`` root, or no movable joint.
    """
    file = Path(path)
    if not file.exists():
        raise ModelError(f"URDF file {file} does not exist; check the path")
    if file.is_dir():
        raise ModelError(f"{file} is a folder, not a URDF file")
    try:
        data = file.read_bytes()
    except OSError as exc:
        raise ModelError(f"cannot read URDF file {file}: {exc.strerror}") from None
    return parse_urdf(data, file)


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
    joints = root.findall("joint")
    if not joints:
        raise ModelError(f"{file} has no joints; ftarm needs an arm with movable joints")
    movable = tuple(j.get("name", "") for j in joints if j.get("type") in MOVABLE_TYPES)
    if not movable:
        raise ModelError(
            f"{file} has no movable joints (only fixed or floating ones); ftarm needs revolute, "
            "continuous or prismatic joints"
        )
    mimic = tuple(
        j.get("name", "")
        for j in joints
        if j.get("type") in MOVABLE_TYPES and j.find("mimic") is not None
    )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ModelError(f"{file} is not UTF-8 text") from None
    return UrdfText(path=file.resolve(), xml=text, movable=movable, mimic=mimic)
