"""Which link pairs of an arm are tested for self-collision: its SRDF, or MoveIt's rule.

An SRDF (the semantic robot description MoveIt uses) lists ``<disable_collisions link1=...
link2=... reason=.../>`` pairs: links that touch by design (adjacent links) or can never meet.
ftarm tests every other pair of links. :func:`srdf_disabled_pairs` reads those pairs and
checks that every link it names exists in the URDF (a stale SRDF is an error, not a silent
no-op).

For a URDF without an SRDF, :func:`adjacent_links` and :func:`always_colliding` give the rule of
MoveIt's setup assistant: disable links joined by a joint, and pairs that are in contact at
every one of a few thousand sampled poses (:data:`INFERENCE_CONTACT`).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from ftarm.defaults import DEFAULT_CLEARANCE
from ftarm.description.urdf import _DOCTYPE, MAX_URDF_BYTES
from ftarm.exceptions import CollisionModelError, suggest
from ftarm.io.files import read_input

#: Sampled poses of the rule used without an SRDF.
INFERENCE_SAMPLES = 2048

#: Without an SRDF, a pair counts as "in contact" at a pose when its convex hulls are closer
#: than this [m], the default clearance: a pair that is that close at every sampled pose
#: touches by design (at the hulls' resolution), and no pose could keep it clear.
INFERENCE_CONTACT = DEFAULT_CLEARANCE

LinkPair = tuple[str, str]


def pair_key(a: str, b: str) -> LinkPair:
    """The pair in a fixed order (sorted), so that (a, b) and (b, a) are the same key."""
    return (a, b) if a <= b else (b, a)


def srdf_disabled_pairs(path: str | os.PathLike[str], links: Iterable[str]) -> set[LinkPair]:
    """The link pairs an SRDF disables.

    Args:
        path: The SRDF file.
        links: The URDF's link names.

    Returns:
        The disabled pairs, each as :func:`pair_key`.

    Raises:
        CollisionModelError: for a missing or malformed file, or a link the URDF does not have
            (with the valid names).
    """
    file = Path(path)
    data = read_input(file, "SRDF", max_bytes=MAX_URDF_BYTES, error=CollisionModelError)
    if _DOCTYPE.search(data):
        raise CollisionModelError(
            f"SRDF {file} declares a DOCTYPE or XML entities; ftarm refuses to read it",
            source=str(file),
        )
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise CollisionModelError(
            f"SRDF {file} is not well-formed XML ({exc})", source=str(file)
        ) from None
    if root.tag != "robot":
        raise CollisionModelError(
            f"{file} is not an SRDF: its root element is <{root.tag}>, not <robot>",
            source=str(file),
        )
    known = set(links)
    pairs: set[LinkPair] = set()
    unknown: list[str] = []
    for element in root.iter("disable_collisions"):
        a, b = element.get("link1", ""), element.get("link2", "")
        unknown += [name for name in (a, b) if name not in known and name not in unknown]
        pairs.add(pair_key(a, b))
    if unknown:
        raise CollisionModelError(
            f"SRDF {file} names link {unknown[0]!r}, which the URDF does not have"
            f"{f' (and {len(unknown) - 1} more)' if len(unknown) > 1 else ''}; "
            f"{suggest(unknown[0], known, limit=12)}; give the arm's own SRDF",
            source=str(file),
            names=tuple(unknown),
        )
    return pairs


def adjacent_links(urdf_xml: str) -> set[LinkPair]:
    """Pairs of links joined by a joint of any type (parent and child) in a URDF's text."""
    root = ET.fromstring(urdf_xml)
    out: set[LinkPair] = set()
    for joint in root.findall("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is not None and child is not None:
            out.add(pair_key(parent.get("link", ""), child.get("link", "")))
    return out


def adjacent_bodies(model: Any) -> set[LinkPair]:
    """Pairs of links joined by a joint of any type in a Pinocchio model (no URDF text): each
    body frame and the nearest body frame above it in the frame tree, as
    :func:`adjacent_links` finds them in the URDF the model was read from.

    Args:
        model: A ``pin.Model`` of the whole robot.
    """
    import pinocchio as pin

    frames = model.frames
    out: set[LinkPair] = set()
    for frame in frames:
        if frame.type != pin.FrameType.BODY:
            continue
        up = frame.parentFrame
        while up != 0 and frames[up].type != pin.FrameType.BODY:
            up = frames[up].parentFrame
        if frames[up].type == pin.FrameType.BODY and frames[up].name != frame.name:
            out.add(pair_key(frames[up].name, frame.name))
    return out


def always_colliding(
    candidates: Sequence[int],
    poses: Iterable[object],
    in_contact: Callable[[object, int], bool],
) -> list[int]:
    """The candidates that are in contact at every pose.

    Args:
        candidates: Pair indices.
        poses: The sampled poses.
        in_contact: ``in_contact(pose, pair)``: whether the pair touches at that pose
            (it is called once per pose for the pairs still in question).

    Returns:
        The pairs in contact at every pose, in the order of ``candidates``.
    """
    left = list(candidates)
    for pose in poses:
        left = [k for k in left if in_contact(pose, k)]
        if not left:
            break
    return left


__all__ = [
    "INFERENCE_CONTACT",
    "INFERENCE_SAMPLES",
    "LinkPair",
    "adjacent_bodies",
    "adjacent_links",
    "always_colliding",
    "pair_key",
    "srdf_disabled_pairs",
]
