"""What a robot description holds, before any audit: the first look at an arm someone brings.

:func:`inspect_robot` reads a registry arm or a URDF, xacro or MJCF file and reports its
joints (type, limits, velocity limits), the chain to the tip, the frames that look like a tool
point, the xacro file's arguments, the reach and a suggested characteristic length L, a
non-singular nominal pose to start from, whether collision geometry and an SRDF were found,
and the command lines to audit and optimise it. Nothing here compiles a kernel: every
Jacobian is Pinocchio's, one pose at a time.
"""

from __future__ import annotations

import itertools
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ftarm.arm.arm import Arm, load_arm
from ftarm.arm.model import natural_end_effectors
from ftarm.arm.registry import registry
from ftarm.arm.structure import structural_check
from ftarm.cell.collision import has_geometry_source
from ftarm.exceptions import ModelError
from ftarm.measures.locked import fault_tolerance

#: Poses drawn to choose the suggested nominal pose (Pinocchio Jacobians, one at a time).
POSE_SAMPLES = 256

#: Share of each joint's range kept clear of its limits by the suggested pose.
POSE_MARGIN = 0.1

#: The namespaces xacro accepts for its elements (files in the wild use all three).
_XACRO_NAMESPACES = (
    "http://www.ros.org/wiki/xacro",
    "http://ros.org/wiki/xacro",
    "http://wiki.ros.org/xacro",
)


@dataclass(frozen=True)
class JointInfo:
    """One movable joint of the whole robot.

    Attributes:
        name: The joint's name.
        kind: ``"revolute"``, ``"continuous"`` or ``"prismatic"`` (or Pinocchio's name for
            another type).
        lower: Lower position limit [rad or m] (``-inf`` for a continuous joint).
        upper: Upper position limit [rad or m].
        velocity: Velocity limit [rad/s or m/s] (``None`` when the description gives none).
        unit: ``"rad"`` or ``"m"``.
        in_chain: Whether it is one of the arm's joints (on the chain to the tip).
    """

    name: str
    kind: str
    lower: float
    upper: float
    velocity: float | None
    unit: str
    in_chain: bool


@dataclass(frozen=True)
class Inspection:
    """What :func:`inspect_robot` found.

    Attributes:
        robot: The arm's name.
        source: The registry name, or the file.
        format: ``"registry"``, ``"urdf"``, ``"xacro"`` or ``"mjcf"``.
        joints: Every movable joint of the whole robot, root to leaves.
        chain: The arm joints, root to tip (the columns of J).
        tip: The tip frame used.
        tip_note: How the tip was chosen.
        tips: Frames that look like a tool point (end-effector-like names on a hand or at a
            branch end) first, then the bodies at the branch ends.
        xacro_args: The xacro file's arguments and their defaults (``None``: no default).
        reach: Length of the chain from the first arm joint to the tip [m].
        suggested_length: A characteristic length L for the task [m]: half the reach (the
            registry's arms use about that).
        task: The task space of the suggested pose (the position task after a dead end).
        nominal: A suggested nominal pose [rad or m]: of :data:`POSE_SAMPLES` poses clear of
            the limits by :data:`POSE_MARGIN` of their range, the best worst case (or, where
            every worst case is 0, the best smallest singular value).
        nominal_worst_case: The worst case at ``nominal`` (unitless, with L = ``length``).
        nominal_clearance: Whether ``nominal`` was checked clear of the arm's links and its
            cell, in one line: ``"clear of ... by 10 mm (...)"``, ``"not clear: ..."`` (none of
            the poses drawn was), or ``"not checked: ..."`` (no collision geometry, or meshes
            that cannot be read).
        nominal_sigma_min: The smallest singular value of the healthy J there (unitless).
        length: The L of those two numbers [m].
        collision_geometry: Whether the description has collision elements ftarm can check.
        srdf: The SRDF found (the registry's), or ``None``.
        dead_end: Why the arm's task leaves nothing to search (no redundancy, a structural
            zero), or ``None``; the suggested pose and commands are then for the position
            task.
        commands: Command lines to audit and optimise the arm.
        notes: What the loading found worth telling (a renamed package folder).
        geometry_warning: One line on collision meshes far from their links
            (:mod:`ftarm.cell.misplaced`), or ``None``.
    """

    robot: str
    source: str
    format: str
    joints: tuple[JointInfo, ...]
    chain: tuple[str, ...]
    tip: str
    tip_note: str
    tips: tuple[str, ...]
    xacro_args: Mapping[str, str | None]
    reach: float
    suggested_length: float
    task: str
    nominal: NDArray[np.float64] = field(repr=False)
    nominal_worst_case: float
    nominal_sigma_min: float
    length: float
    collision_geometry: bool
    srdf: str | None
    dead_end: str | None
    commands: tuple[str, ...]
    notes: tuple[str, ...] = ()
    geometry_warning: str | None = None
    nominal_clearance: str = "not checked"

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary (units in the key names' documentation above)."""
        return {
            "robot": self.robot,
            "source": self.source,
            "format": self.format,
            "joints": [
                {
                    "name": j.name,
                    "type": j.kind,
                    "lower": _finite_or_none(j.lower),
                    "upper": _finite_or_none(j.upper),
                    "velocity": j.velocity,
                    "unit": j.unit,
                    "in_chain": j.in_chain,
                }
                for j in self.joints
            ],
            "chain": list(self.chain),
            "tip": self.tip,
            "tip_note": self.tip_note,
            "tips": list(self.tips),
            "xacro_args": dict(self.xacro_args),
            "reach": self.reach,
            "suggested_length": self.suggested_length,
            "task": self.task,
            "nominal": self.nominal.tolist(),
            "nominal_worst_case": self.nominal_worst_case,
            "nominal_sigma_min": self.nominal_sigma_min,
            "nominal_clearance": self.nominal_clearance,
            "length": self.length,
            "collision_geometry": self.collision_geometry,
            "srdf": self.srdf,
            "dead_end": self.dead_end,
            "commands": list(self.commands),
            "notes": list(self.notes),
            "geometry_warning": self.geometry_warning,
        }


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def inspect_robot(
    name_or_path: str | os.PathLike[str],
    *,
    tip: str | None = None,
    joints: Sequence[str] | None = None,
    task: str | None = None,
    length: float | None = None,
    format: str = "auto",
    xacro_args: Mapping[str, str] | None = None,
    packages: Mapping[str, str | os.PathLike[str]] | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    tool: Sequence[float] | None = None,
    seed: int = 0,
) -> Inspection:
    """Inspect a registry arm or a description file.

    Args:
        name_or_path: As for :func:`~ftarm.arm.arm.load_arm`.
        tip: The tip frame (default: the registry's, the end of an unbranched robot, or the
            first frame that looks like a tool point).
        joints: The arm joints (default: the chain from the root to the tip).
        task: The task space of the suggested pose (default: the arm's).
        length: The L of the suggested pose's numbers [m] (default: the arm's).
        format: As for :func:`~ftarm.arm.arm.load_arm`.
        xacro_args: As for :func:`~ftarm.arm.arm.load_arm`.
        packages: As for :func:`~ftarm.arm.arm.load_arm`.
        package_dirs: As for :func:`~ftarm.arm.arm.load_arm`.
        tool: As for :func:`~ftarm.arm.arm.load_arm`.
        seed: Seed of the poses drawn for the suggested pose.

    Raises:
        ModelError, RobotNotFoundError, FrameNotFoundError: as :func:`~ftarm.arm.arm.load_arm`;
            a branched robot with no frame that looks like a tool point needs ``tip``.
    """
    key = os.fspath(name_or_path)
    spec = registry().get(key) if format == "auto" else None
    options: dict[str, Any] = {"joints": joints, "task": task, "length": length, "format": format}
    if xacro_args:
        options["xacro_args"] = xacro_args
    if packages or package_dirs:
        options.update(packages=packages, package_dirs=package_dirs)
    if tool is not None:
        options["tool"] = tool
    tip_note = "given" if tip is not None else "the registry's" if spec else "the end of the chain"
    try:
        arm = load_arm(key, tip=tip, **options)
    except ModelError as exc:  # a branched robot: try the first tool-point-like frame
        if tip is not None or exc.parameter != "tip":
            raise
        effectors = _effectors(_whole_robot(key, format, xacro_args, packages, package_dirs))
        if not effectors:
            raise
        arm = load_arm(key, tip=effectors[0], **options)
        tip_note = "the first frame that looks like a tool point (give --tip to change it)"
    given = _given_options(joints, task, length, xacro_args, packages, package_dirs, tool)
    return _inspection(arm, spec.name if spec else key, spec is not None, tip_note, seed, given)


def _given_options(
    joints: Sequence[str] | None,
    task: str | None,
    length: float | None,
    xacro_args: Mapping[str, str] | None,
    packages: Mapping[str, str | os.PathLike[str]] | None,
    package_dirs: Sequence[str | os.PathLike[str]],
    tool: Sequence[float] | None,
) -> str:
    """The command-line options that load the same arm again (the suggested commands' part)."""
    from shlex import quote

    parts = [f"--package {quote(f'{k}={os.fspath(v)}')}" for k, v in (packages or {}).items()]
    parts += [f"--package-dir {quote(os.fspath(d))}" for d in package_dirs]
    parts += [f"--xacro-arg {quote(f'{k}:={v}')}" for k, v in (xacro_args or {}).items()]
    if joints:
        parts.append(f"--joints {quote(','.join(joints))}")
    if tool is not None:
        parts.append("--tool " + ",".join(f"{float(v):g}" for v in tool))
    if task is not None:
        parts.append(f"--task {quote(task)}")
    if length is not None:
        parts.append(f"--length {float(length):g}")
    return "".join(f" {p}" for p in parts)


def _whole_robot(
    key: str,
    format: str,
    xacro_args: Mapping[str, str] | None,
    packages: Mapping[str, str | os.PathLike[str]] | None,
    package_dirs: Sequence[str | os.PathLike[str]],
) -> Any:
    from ftarm.description.packages import PackageSearch
    from ftarm.description.sources import read_description

    search = PackageSearch.of(packages, package_dirs)
    return read_description(key, format=format, xacro_args=xacro_args, packages=search).full


def _inspection(
    arm: Arm, source: str, registered: bool, tip_note: str, seed: int, given: str = ""
) -> Inspection:
    full = arm.kin.full_model
    structure = structural_check(arm, method="direct", samples=64)
    dead_end = _dead_end(arm, structure)
    if dead_end is not None and arm.task.name != "position":
        arm = arm.with_task("position", arm.length)  # the task the dead end suggests
    collisions = has_geometry_source(arm.kin) and _has_collision(arm)
    clear, checked = _clearance_test(arm) if collisions else (None, "no collision geometry")
    nominal, worst, sigma_min = suggest_pose(arm, seed=seed, clear=clear)
    if clear is None:
        clearance = f"not checked: {checked}"
    elif clear(nominal):
        clearance = f"clear of {checked}"
    else:
        clearance = f"not clear: none of {POSE_SAMPLES} poses drawn is clear of {checked}"
    reach = chain_reach(arm, nominal)
    spec = registry().get(arm.name) if registered else None
    kind = "registry" if registered else arm.kin.format
    xacro = _xacro_arguments(arm.kin.urdf) if arm.kin.format == "xacro" else {}
    return Inspection(
        robot=arm.name,
        source=source,
        format=kind,
        joints=_joints(full, set(arm.joint_names)),
        chain=arm.joint_names,
        tip=arm.tip,
        tip_note=tip_note,
        tips=_tip_candidates(full),
        xacro_args=xacro,
        reach=reach,
        suggested_length=_round2(reach / 2) if reach > 0 else arm.length,
        task=arm.task.name,
        nominal=nominal,
        nominal_worst_case=worst,
        nominal_sigma_min=sigma_min,
        nominal_clearance=clearance,
        length=arm.length,
        collision_geometry=collisions,
        geometry_warning=_misplaced(arm) if collisions else None,
        srdf=None if spec is None or spec.srdf is None else str(spec.srdf),
        dead_end=dead_end,
        commands=_commands(arm, source, registered, nominal, dead_end, given),
        notes=tuple(arm.kin.notes),
    )


def suggest_pose(
    arm: Arm,
    *,
    samples: int = POSE_SAMPLES,
    seed: int = 0,
    clear: Callable[[NDArray[np.float64]], bool] | None = None,
) -> tuple[NDArray[np.float64], float, float]:
    """A non-singular pose clear of the limits: ``(q, worst case, smallest singular value)``.

    Of ``samples`` poses drawn in the limits shrunk by :data:`POSE_MARGIN` of each range, the
    one with the best worst case; where every worst case is 0 (no redundancy, or a joint whose
    failure is always singular), the one with the best smallest singular value of J.

    Args:
        arm: The arm.
        samples: Poses drawn.
        seed: Their seed.
        clear: Whether a pose is clear of collisions: the best pose for which it is true,
            else (none is) the best of all; ``None``: collisions are not looked at.
    """
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(arm.lower, dtype=float), np.asarray(arm.upper, dtype=float)
    lo = np.where(np.isfinite(lo), lo, -math.pi)
    hi = np.where(np.isfinite(hi), hi, math.pi)
    span = hi - lo
    Q = lo + POSE_MARGIN * span + (1 - 2 * POSE_MARGIN) * span * rng.random((samples, arm.n))
    keys: list[tuple[float, float, int]] = []
    for k, q in enumerate(Q):
        J = arm.jacobian(q)
        ft = fault_tolerance(J)
        singular = np.linalg.svd(J, compute_uv=False)
        sigma_min = float(singular[-1]) if J.shape[0] <= J.shape[1] else 0.0
        keys.append((float(ft.worst_case), sigma_min, -k))  # ties: the first drawn
    keys.sort(reverse=True)
    best = next((key for key in keys if clear is None or clear(Q[-key[2]])), keys[0])
    return Q[-best[2]].copy(), best[0], best[1]


def _clearance_test(arm: Arm) -> tuple[Callable[[NDArray[np.float64]], bool] | None, str]:
    """The test :func:`suggest_pose` uses, ``(is clear, what it checks)``: the arm's links and
    its default cell (a registry arm's, else a floor) kept :data:`DEFAULT_CLEARANCE` apart on
    the convex hulls of the collision meshes (which contain the meshes); ``(None, why not)``
    when the meshes cannot be read."""
    from ftarm.cell.collision import arm_collision_model
    from ftarm.defaults import DEFAULT_CLEARANCE

    try:
        model = arm_collision_model(arm)
    except (ModelError, OSError) as exc:
        return None, f"the collision model could not be built ({exc})"
    pairs = model.describe()
    names = ", ".join(o.name for o in model.cell.obstacles) or "no obstacles"
    what = (
        f"the arm's links and its cell ({model.cell.source}: {names}) by "
        f"{DEFAULT_CLEARANCE * 1e3:g} mm ({pairs['self_pairs']} self pairs, "
        f"{pairs['cell_pairs']} with the cell, on the convex hulls of the collision meshes)"
    )
    return (lambda q: model.is_clear(q, DEFAULT_CLEARANCE)), what


def chain_reach(arm: Arm, q: NDArray[np.float64]) -> float:
    """Length [m] of the chain of joint origins from the first arm joint to the tip at ``q``."""
    model = arm.kin.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, arm.to_pinocchio(np.asarray(q, dtype=float)))
    points = [np.array(data.oMi[j].translation) for j in range(1, model.njoints)]
    points.append(arm.tip_pose(q)[1])
    return float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(points)))


def _round2(value: float) -> float:
    """``value`` to two significant figures."""
    digits = 1 - math.floor(math.log10(abs(value)))
    return round(value, digits)


def _joints(full: Any, chain: set[str]) -> tuple[JointInfo, ...]:
    out = []
    for jid in range(1, full.njoints):
        joint = full.joints[jid]
        if joint.nv == 0:
            continue
        name = full.names[jid]
        short = joint.shortname()
        prismatic = "JointModelP" in short
        continuous = joint.nq == 2 and joint.nv == 1
        kind = "prismatic" if prismatic else "continuous" if continuous else "revolute"
        if joint.nv != 1:
            kind = short
        lower = -math.inf if continuous else float(full.lowerPositionLimit[joint.idx_q])
        upper = math.inf if continuous else float(full.upperPositionLimit[joint.idx_q])
        velocity = float(full.velocityLimit[joint.idx_v])
        out.append(
            JointInfo(
                name=name,
                kind=kind,
                lower=lower,
                upper=upper,
                velocity=velocity if math.isfinite(velocity) and velocity > 0 else None,
                unit="m" if prismatic else "rad",
                in_chain=name in chain,
            )
        )
    return tuple(out)


def _children(full: Any) -> dict[int, int]:
    children: dict[int, int] = {}
    for jid in range(1, full.njoints):
        children[full.parents[jid]] = children.get(full.parents[jid], 0) + 1
    return children


def _effectors(full: Any) -> list[str]:
    """Frames named like a tool point on a hand or at a branch end."""
    return natural_end_effectors(full, _children(full))


def _tip_candidates(full: Any) -> tuple[str, ...]:
    children = _children(full)
    effectors = natural_end_effectors(full, children)
    ends = [
        f.name
        for f in full.frames
        if f.type == pin.FrameType.BODY
        and f.parentJoint > 0
        and children.get(f.parentJoint, 0) == 0
        and f.name not in effectors
    ]
    return tuple(dict.fromkeys([*effectors, *ends]))


def _xacro_arguments(path: Path | None) -> dict[str, str | None]:
    """The ``<xacro:arg>`` elements of the top file (included files are not read)."""
    if path is None:
        return {}
    from ftarm.description.urdf import MAX_URDF_BYTES
    from ftarm.io.files import read_input

    data = read_input(path, "xacro", max_bytes=MAX_URDF_BYTES, error=ModelError)
    try:
        root = ET.fromstring(data)
    except ET.ParseError:
        return {}
    return {
        str(node.get("name")): node.get("default")
        for namespace in _XACRO_NAMESPACES
        for node in root.iter(f"{{{namespace}}}arg")
        if node.get("name")
    }


def _has_collision(arm: Arm) -> bool:
    xml = arm.kin.xml
    return xml is not None and "<collision" in xml


def _misplaced(arm: Arm) -> str | None:
    """The warning on collision meshes far from their links; ``None`` also when the meshes
    cannot be loaded (the commands that use them say why)."""
    import pinocchio as pin

    from ftarm.cell.misplaced import misplaced_meshes
    from ftarm.exceptions import ModelError

    try:
        geom = arm.kin.geometry_model(pin.GeometryType.COLLISION)
    except ModelError:
        return None
    return misplaced_meshes(arm.kin.full_model, geom)


def _dead_end(arm: Arm, structure: Any) -> str | None:
    if arm.n <= arm.m:
        return (
            f"no redundancy for the {arm.task.name} task ({arm.n} joints, {arm.m} task "
            "dimensions): every locked joint leaves it singular; try --task position"
        )
    if structure.intolerant:
        names = ", ".join(arm.joint_names[f] for f in structure.intolerant)
        return (
            f"structurally intolerant in the {arm.task.name} task (locking {names} leaves it "
            "singular at every pose); try --task position"
        )
    if structure.nearly:
        names = ", ".join(arm.joint_names[f] for f in structure.nearly)
        return (
            f"nearly structurally intolerant in the {arm.task.name} task (locking {names} leaves "
            "it nearly singular at every pose: axes that miss a common point by small offsets); "
            "try --task position"
        )
    return None


def _commands(
    arm: Arm,
    source: str,
    registered: bool,
    q: NDArray[np.float64],
    dead_end: str | None,
    given: str = "",
) -> tuple[str, ...]:
    """The commands to audit, optimise and show the arm: loaded as it was (``given``: its
    packages, tool, task ...), at the description's tip (a tool's frame is made again by
    ``--tool``)."""
    from shlex import quote

    flag = "--mjcf" if arm.kin.format == "mjcf" else "--urdf"
    robot = (source if registered else f"{flag} {quote(source)}") + given
    tip = "" if registered else f" --tip {arm.kin.description_tip}"
    task = " --task position" if dead_end and " --task " not in given else ""
    q_text = ",".join(f"{v:.3f}" for v in q)
    return (
        f"ftarm audit {robot}{tip}{task} --q {q_text}",
        f"ftarm optimize {robot}{tip}{task}",
        f"ftarm show {robot}{tip}{task} --q {q_text} --lock 1 --html {arm.name}.html",
    )


__all__ = ["POSE_MARGIN", "POSE_SAMPLES", "Inspection", "JointInfo", "chain_reach",
           "inspect_robot", "suggest_pose"]  # fmt: skip
