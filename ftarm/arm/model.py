"""The kinematic model of an arm, built from a Pinocchio model in named steps.

Whatever the way in (a registry name, a URDF or xacro file, an MJCF file, or a ``pin.Model``
the caller built), the same steps turn the whole robot into an arm:

1. :func:`default_tip` / :func:`select_joints`: the tip frame and the arm joints on the chain
   from the root to it;
2. :func:`reference_configuration`: the value every other joint is held at (fixed);
3. :func:`reduce_model`: ``pin.buildReducedModel`` down to the arm joints;
4. :func:`joint_limits`: joint kinds and limits of the arm joints;
5. :func:`named_poses`: stored poses checked against the arm, plus ``zero`` and ``middle``.

:class:`ArmModel` holds the kinematics only. What a registry entry adds (named poses, the
default task and length, a description) lives apart, in :class:`ArmDefaults`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.registry import RobotSpec
from ftarm.description.packages import PackageSearch
from ftarm.exceptions import (
    FrameNotFoundError,
    InvalidInputError,
    JointNotFoundError,
    ModelError,
    suggest,
)

#: Tolerance [rad or m] when checking a configuration against the joint limits.
LIMIT_TOL = 1e-9

#: Limits beyond this [rad or m] mean "no limit" (URDFs without limits give +-1.79e308).
_NO_LIMIT = 1e6


@dataclass(frozen=True)
class ArmModel:
    """The kinematic model of an arm, independent of the task space. Its arrays are read-only.

    Attributes:
        name: Registry name, the file stem, or the name given with the model.
        urdf: The file the model was read from (URDF, xacro or MJCF), or ``None`` for a model
            built in memory.
        package_dirs: Folders that resolve ``package://`` mesh URIs.
        model: The reduced Pinocchio model (arm joints only).
        full_model: The Pinocchio model of the whole robot.
        full_q: Configuration of ``full_model`` holding the fixed joints' values.
        tip: Tip frame name.
        joint_names: Arm joints, root to tip.
        fixed: Values of the joints the model holds still (not arm joints) [rad or m].
        prismatic: Which arm joints are prismatic.
        continuous: Which arm joints are continuous (no limits; two Pinocchio coordinates).
        lower: Lower limits [rad or m]; ``-pi`` for continuous joints.
        upper: Upper limits [rad or m]; ``pi`` for continuous joints.
        xml: The URDF text (after xacro expansion), or ``None`` for MJCF and in-memory models.
        geometry: A visual ``pin.GeometryModel`` given with the model (MJCF, a
            ``RobotWrapper``), or ``None`` to build it from the URDF.
        format: Where the model came from: ``"urdf"``, ``"xacro"``, ``"mjcf"`` or
            ``"pinocchio"``.
        collision: A collision ``pin.GeometryModel`` of the whole robot given with the model
            (``Arm.from_pinocchio(collision=...)``, a ``RobotWrapper``'s ``collision_model``),
            or ``None`` to build it from the URDF.
        entry: The registry-format entry the arm was loaded from (a registry name, a TOML file
            outside the registry, a URDF with its TOML beside it), or ``None``: its ``srdf``
            and ``[cell]`` are the collision checks' defaults.
        packages: Where the description's ROS packages are (after ``package_dirs``), or
            ``None``.
        notes: One line per thing the loading found worth telling (a renamed package).
        tool: The tool on the tip, ``(x, y, z[, roll, pitch, yaw])`` [m, rad] in the frame it
            is on, or ``None``; ``tip`` is then :data:`TOOL_FRAME`.
        tool_on: The frame the tool is on (the description's tip), or ``None``.
    """

    name: str
    urdf: Path | None
    package_dirs: tuple[Path, ...]
    model: Any
    full_model: Any
    full_q: NDArray[np.float64]
    tip: str
    joint_names: tuple[str, ...]
    fixed: Mapping[str, float]
    prismatic: NDArray[np.bool_]
    continuous: NDArray[np.bool_]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    xml: str | None = field(default=None, repr=False)
    geometry: Any = field(default=None, repr=False)
    format: str = "urdf"
    collision: Any = field(default=None, repr=False)
    entry: RobotSpec | None = field(default=None, repr=False)
    packages: PackageSearch | None = field(default=None, repr=False)
    notes: tuple[str, ...] = ()
    tool: tuple[float, ...] | None = None
    tool_on: str | None = None

    @property
    def description_tip(self) -> str:
        """The tip frame of the description: the frame the tool is on, or the tip itself."""
        return self.tool_on if self.tool_on is not None else self.tip

    @property
    def locked(self) -> Mapping[str, float]:
        """Deprecated name of :attr:`fixed` (in ftarm, "locked" means a failed joint)."""
        return self.fixed

    def visual_geometry(self) -> Any:
        """The visual ``pin.GeometryModel`` of the whole robot (``full_model``).

        Raises:
            ModelError: for an in-memory model given without geometry.
        """
        if self.geometry is not None:
            return self.geometry
        return self.geometry_model(pin.GeometryType.VISUAL)

    def geometry_model(self, kind: Any) -> Any:
        """A ``pin.GeometryModel`` of the whole robot, its meshes checked by
        :mod:`ftarm.description.meshes`.

        Args:
            kind: ``pin.GeometryType.VISUAL`` or ``COLLISION``.

        Raises:
            ModelError: for a mesh outside the description's and the package folders, missing,
                or not a mesh; or an in-memory model given without geometry.

        A collision model given with the model (:attr:`collision`) is returned as a copy.
        """
        from ftarm.description.meshes import build_geometry

        if kind == pin.GeometryType.COLLISION and self.collision is not None:
            return self.collision.copy()
        xml = self.xml
        if xml is None and self.format == "urdf" and self.urdf is not None:
            from ftarm.description.urdf import read_urdf

            xml = read_urdf(self.urdf).xml
        if xml is not None:
            base = self.urdf.parent if self.urdf is not None else Path.cwd()
            return build_geometry(
                self.full_model,
                xml,
                kind,
                base=base,
                package_dirs=self.package_dirs,
                label=self.urdf.name if self.urdf is not None else self.name,
                packages=self.packages,
            )
        if self.format == "mjcf" and self.urdf is not None:
            return pin.buildGeomFromMJCF(self.full_model, str(self.urdf), kind)
        raise ModelError(
            f"{self.name} was given as a Pinocchio model without geometry; pass geometry= "
            "(a pin.GeometryModel) to show it"
        )


@dataclass(frozen=True)
class ArmDefaults:
    """What a registry entry (or a caller) adds to the kinematics.

    Attributes:
        poses: Named poses, one value per arm joint [rad or m].
        description: One line.
        task: Task used when none is given.
        length: Characteristic length used when none is given [m].
    """

    poses: Mapping[str, tuple[float, ...]]
    description: str
    task: str
    length: float


def _read_only(array: NDArray[Any]) -> NDArray[Any]:
    array.setflags(write=False)
    return array


def chain_joints(model: Any, frame: int) -> list[int]:
    """Joint ids from the root to the parent joint of ``frame`` (root first)."""
    jid = model.frames[frame].parentJoint
    chain = []
    while jid > 0:
        chain.append(jid)
        jid = model.parents[jid]
    return chain[::-1]


def frame_id(model: Any, name: str) -> int:
    """Id of the frame ``name``, preferring a body frame when a link and a joint share it.

    Raises:
        FrameNotFoundError: if no frame has that name.
    """
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if not matches:
        raise FrameNotFoundError(
            f"frame {name!r} does not exist; "
            f"{suggest(name, [f.name for f in model.frames], limit=15)}"
        )
    rank = {pin.FrameType.BODY: 0, pin.FrameType.OP_FRAME: 1, pin.FrameType.FIXED_JOINT: 2}
    return min(matches, key=lambda i: rank.get(model.frames[i].type, 3))


#: Words in a frame name that mark a tool point, and words that mark something else on a hand.
_EFFECTOR_WORDS = ("tcp", "tool", "hand", "gripper", "grasp", "eef", "end_effector", "endpoint")
_NOT_EFFECTOR_WORDS = ("finger", "camera", "sensor", "accelerometer", "range", "motor", "optical")


def natural_end_effectors(full: Any, children: dict[int, int]) -> list[str]:
    """Frames named like a tool point (hand, tcp, gripper, ...) on a joint at a branch end or
    on a hand: a joint whose child joints are all branch ends (its fingers).

    Args:
        full: The Pinocchio model of the whole robot.
        children: Number of child joints of each joint id.
    """
    leaves = {j for j in range(1, full.njoints) if children.get(j, 0) == 0}
    hands = {
        j
        for j in range(1, full.njoints)
        if j not in leaves
        and all(c in leaves for c in range(1, full.njoints) if full.parents[c] == j)
    }
    out = []
    for f in full.frames:
        name = f.name.lower()
        if (
            f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
            and f.parentJoint in leaves | hands
            and any(w in name for w in _EFFECTOR_WORDS)
            and not any(w in name for w in _NOT_EFFECTOR_WORDS)
        ):
            out.append(f.name)
    return out


def default_tip(full: Any, label: str) -> str:
    """The last body of an unbranched robot.

    Raises:
        ModelError: for a branched robot, listing its likely end effectors (frames named like
            a hand or a tool point on a hand) and the frames at the branch ends.
    """
    children: dict[int, int] = {}
    for jid in range(1, full.njoints):
        children[full.parents[jid]] = children.get(full.parents[jid], 0) + 1
    if any(count > 1 for count in children.values()):
        ends = sorted(
            f.name
            for f in full.frames
            if f.type == pin.FrameType.BODY and children.get(f.parentJoint, 0) == 0
        )
        effectors = natural_end_effectors(full, children)
        likely = f"likely end effectors: {', '.join(effectors[:8])}; " if effectors else ""
        raise ModelError(
            f"{label} is a branched robot: give the tip frame with `tip` "
            f"({likely}frames at the branch ends: {', '.join(ends[:12])})",
            parameter="tip",
        )
    last = full.njoints - 1
    bodies = [f.name for f in full.frames if f.parentJoint == last]
    return bodies[-1]


def _check_arm_joint(
    full: Any,
    name: str,
    tip: str,
    chain_names: Sequence[str],
    multi: set[str],
    mimic: Sequence[str],
    label: str,
) -> None:
    names = list(full.names)[1:]
    if name not in names:
        raise JointNotFoundError(
            f"joint {name!r} is not a movable joint of {label}; {suggest(name, names)}"
        )
    if name not in chain_names:
        raise JointNotFoundError(
            f"joint {name!r} is not on the chain from the root to {tip!r}; joints on "
            f"that chain: {', '.join(chain_names) or 'none'}"
        )
    if name in multi:
        raise ModelError(
            f"joint {name!r} is a floating or planar joint; ftarm measures arms on a "
            "fixed base and holds it at its neutral placement"
        )
    if name in mimic:
        raise ModelError(
            f"joint {name!r} mimics another joint and cannot be an arm joint; ftarm holds "
            "mimic joints fixed with the other non-arm joints"
        )


def select_joints(
    full: Any,
    tip: str,
    joints: Sequence[str] | None,
    *,
    mimic: Sequence[str] = (),
    label: str = "the model",
) -> tuple[str, ...]:
    """The arm joints: ``joints`` in chain order, or every 1-DOF joint on the chain to ``tip``.

    Args:
        full: The whole robot's Pinocchio model.
        tip: Tip frame name (it must exist).
        joints: Requested arm joints, or ``None`` for the whole chain.
        mimic: Joints that mimic another one (never arm joints).
        label: How messages name the model (a file name).

    Raises:
        JointNotFoundError: for a joint not in the model or not on the chain.
        ModelError: for a floating, planar or mimic joint, or an empty chain.
        InvalidInputError: for a joint named twice.
    """
    chain = chain_joints(full, frame_id(full, tip))
    chain_names = [full.names[j] for j in chain]
    multi = {full.names[j] for j in chain if full.joints[j].nv != 1}  # floating, planar
    if joints is None:
        arm = [n for n in chain_names if n not in mimic and n not in multi]
    else:
        for name in joints:
            _check_arm_joint(full, name, tip, chain_names, multi, mimic, label)
        if len(set(joints)) != len(joints):
            raise InvalidInputError("the joint list names a joint twice")
        arm = [n for n in chain_names if n in set(joints)]
    if not arm:
        raise ModelError(f"there are no movable joints on the chain from the root to {tip!r}")
    return tuple(arm)


def _fixed_value(full: Any, jid: int, fixed: Mapping[str, float]) -> float:
    """The value a non-arm joint is held at: as given, or 0 moved inside its limits."""
    name = full.names[jid]
    joint = full.joints[jid]
    lo = full.lowerPositionLimit[joint.idx_q]
    hi = full.upperPositionLimit[joint.idx_q]
    if joint.nq == 1:
        value = float(fixed.get(name, min(max(0.0, lo), hi)))
        if not lo - LIMIT_TOL <= value <= hi + LIMIT_TOL:
            raise InvalidInputError(
                f"fixed joint {name!r} = {value} is outside its limits [{lo:.6g}, {hi:.6g}]"
            )
        return value
    if joint.nq > 2 and name in fixed:
        raise ModelError(
            f"joint {name!r} has {joint.nq} coordinates (a floating or planar joint); it is "
            "held at its neutral placement and cannot take a value in [fixed]"
        )
    return float(fixed.get(name, 0.0))


def reference_configuration(
    full: Any, arm_joints: Sequence[str], fixed: Mapping[str, float], label: str = "the model"
) -> tuple[NDArray[np.float64], list[int]]:
    """The whole robot's configuration with every non-arm joint at its fixed value.

    Args:
        full: The whole robot's Pinocchio model.
        arm_joints: The arm joints (left at their neutral value here).
        fixed: Values [rad or m] of non-arm joints; others are held at 0 moved inside their
            limits, floating and planar joints at their neutral placement.
        label: How messages name the model (a file name).

    Returns:
        ``(q_ref, ids)``: the configuration and the ids of the fixed joints.

    Raises:
        JointNotFoundError: for a name in ``fixed`` that is not a joint of the model.
        InvalidInputError: for a value outside the joint's limits.
        ModelError: for a value given to a floating or planar joint.
    """
    names = list(full.names)[1:]
    for name in fixed:
        if name not in names:
            raise JointNotFoundError(
                f"fixed joint {name!r} is not a movable joint of {label}; {suggest(name, names)}"
            )
    q_ref = pin.neutral(full)
    ids = []
    for jid in range(1, full.njoints):
        if full.names[jid] in arm_joints:
            continue
        joint = full.joints[jid]
        value = _fixed_value(full, jid, fixed)
        if joint.nq == 1:
            q_ref[joint.idx_q] = value
        elif joint.nq == 2:
            q_ref[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
        ids.append(jid)
    return q_ref, ids


def reduce_model(
    full: Any,
    fixed_ids: Sequence[int],
    q_ref: NDArray[np.float64],
    arm_joints: Sequence[str],
    label: str = "the model",
) -> Any:
    """``pin.buildReducedModel`` holding ``fixed_ids`` at ``q_ref``; checks what is left.

    Raises:
        ModelError: if the reduced model does not have exactly the arm joints, each of one
            degree of freedom.
    """
    model = pin.buildReducedModel(full, list(fixed_ids), q_ref) if fixed_ids else full.copy()
    if list(model.names)[1:] != list(arm_joints):
        raise ModelError(f"reducing {label} to {list(arm_joints)} gave {list(model.names)[1:]}")
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        if joint.nv != 1:
            raise ModelError(
                f"joint {model.names[jid]!r} ({joint.shortname()}) has {joint.nv} degrees of "
                "freedom"
            )
    return model


def joint_limits(model: Any, length: float) -> tuple[NDArray[Any], ...]:
    """Joint kinds and limits of a reduced model's joints.

    Joints without limits are sampled over one turn, or over ``+-length`` for prismatic ones.

    Args:
        model: The reduced model (1-DOF joints only).
        length: Range [m] given to a prismatic joint without limits.

    Returns:
        ``(prismatic, continuous, lower, upper)``, each of shape ``(n,)`` [rad or m].
    """
    joints = [model.joints[i] for i in range(1, model.njoints)]
    kinds = [j.shortname() for j in joints]
    prismatic = np.array(["Prismatic" in k or k.startswith("JointModelP") for k in kinds])
    continuous = np.array([j.nq == 2 for j in joints])
    idx_q = [j.idx_q for j in joints]
    lower = np.where(continuous, -math.pi, model.lowerPositionLimit[idx_q])
    upper = np.where(continuous, math.pi, model.upperPositionLimit[idx_q])
    huge = np.abs(lower) > _NO_LIMIT
    lower[huge] = np.where(prismatic[huge], -length, -math.pi)
    huge = np.abs(upper) > _NO_LIMIT
    upper[huge] = np.where(prismatic[huge], length, math.pi)
    for i in np.flatnonzero(~continuous & ~(lower < upper)):  # NaN fails the test too
        name, unit = model.names[int(i) + 1], "m" if prismatic[i] else "rad"
        if lower[i] == upper[i]:
            raise ModelError(
                f"joint {name!r} cannot move: its lower and upper limits are both "
                f"{lower[i]:g} {unit}; give it a range, or leave it out of the arm's joints "
                "(it is then held at that value)"
            )
        raise ModelError(
            f"joint {name!r} has its lower limit {lower[i]:g} {unit} above its upper limit "
            f"{upper[i]:g} {unit} (or one that is not a number); fix the limits"
        )
    return prismatic, continuous, lower, upper


def velocity_limits(kin: ArmModel, given: ArrayLike | None = None) -> NDArray[np.float64]:
    """The arm's joint velocity limits [rad/s or m/s]: given ones, or the description's.

    Args:
        kin: The arm's kinematic model.
        given: One positive finite limit per arm joint, or ``None`` for the description's.

    Returns:
        Shape ``(n,)``.

    Raises:
        InvalidInputError: for given limits of the wrong length, or not positive and finite.
        ModelError: when the description gives a joint no (or no finite, positive) limit.
    """
    n = len(kin.joint_names)
    if given is not None:
        v = np.asarray(given, dtype=float).ravel()
        if v.shape != (n,) or not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise InvalidInputError(
                f"give {n} positive velocity limits, one per joint of {kin.name} "
                f"({', '.join(kin.joint_names)}) [rad/s or m/s], got {np.asarray(given).tolist()}"
            )
        return v
    model = kin.model
    idx = [model.joints[i].idx_v for i in range(1, model.njoints)]
    v = np.array(model.velocityLimit, dtype=float)[idx]
    bad = [name for name, x in zip(kin.joint_names, v, strict=True) if not 0 < x < _NO_LIMIT]
    if bad:
        raise ModelError(
            f"the description gives no velocity limit for {', '.join(bad)}; give "
            f"--velocity-limits with {n} values [rad/s or m/s] (library: velocity_limits=)"
        )
    return v


def named_poses(
    poses: Mapping[str, Sequence[float]],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    owner: str,
) -> dict[str, tuple[float, ...]]:
    """Stored poses checked for length, plus ``zero`` (when inside the limits) and ``middle``.

    Raises:
        ModelError: for a pose with the wrong number of values.
    """
    n = len(lower)
    named: dict[str, tuple[float, ...]] = {}
    for name, values in poses.items():
        if len(values) != n:
            raise ModelError(f"pose {name!r} of {owner} has {len(values)} values, not {n}")
        named[name] = tuple(float(v) for v in values)
    zero = np.zeros(n)
    if "zero" not in named and np.all((zero >= lower) & (zero <= upper)):
        named["zero"] = tuple(zero)
    named.setdefault("middle", tuple(float(v) for v in 0.5 * (lower + upper)))
    return named


def _joint_value(model: Any, q: NDArray[np.float64], jid: int) -> float:
    """Value [rad or m] of joint ``jid`` in a Pinocchio configuration (angle of (cos, sin))."""
    joint = model.joints[jid]
    if joint.nq == 2:
        return math.atan2(q[joint.idx_q + 1], q[joint.idx_q])
    return float(q[joint.idx_q])


#: The frame ftarm adds for a tool (``--tool``): the tool point becomes the arm's tip.
TOOL_FRAME = "ftarm_tool"


def tool_placement(tool: Sequence[float]) -> Any:
    """The ``pin.SE3`` of a tool ``(x, y, z[, roll, pitch, yaw])`` [m, rad] in its frame.

    Raises:
        InvalidInputError: for anything but three or six finite numbers.
    """
    try:
        values = [float(v) for v in tool]
    except (TypeError, ValueError):
        values = []
    if len(values) not in (3, 6) or not all(math.isfinite(v) for v in values):
        raise InvalidInputError(
            f"the `tool` is x,y,z[,roll,pitch,yaw] in metres and radians, got {tool!r}",
            parameter="tool",
        )
    rpy = values[3:] if len(values) == 6 else [0.0, 0.0, 0.0]
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(values[:3]))


def attach_tool(kin: ArmModel, tool: Sequence[float]) -> ArmModel:
    """``kin`` with a tool on its tip: a fixed transform from the tip frame, in the tip frame.

    The tool point becomes the tip (:data:`TOOL_FRAME`), in the arm's model and the whole
    robot's, so every Jacobian, search and scene is of the tool point.

    Raises:
        InvalidInputError: for a bad ``tool``.
        ModelError: for an arm that has a tool already.
    """
    placement = tool_placement(tool)
    if kin.tool is not None:
        raise ModelError(f"{kin.name} has a tool already; give one tool")
    models = []
    for source in (kin.model, kin.full_model):
        model = source.copy()
        fid = frame_id(model, kin.tip)
        parent = model.frames[fid]
        frame = pin.Frame(
            TOOL_FRAME,
            parent.parentJoint,
            fid,
            parent.placement * placement,
            pin.FrameType.OP_FRAME,
        )
        model.addFrame(frame)
        models.append(model)
    values = tuple(float(v) for v in tool)
    warning = _long_tool(kin, values)
    return replace(
        kin,
        model=models[0],
        full_model=models[1],
        tip=TOOL_FRAME,
        tool=values,
        tool_on=kin.tip,
        notes=kin.notes if warning is None else (*kin.notes, warning),
    )


def _long_tool(kin: ArmModel, tool: tuple[float, ...]) -> str | None:
    """A note when the tool is longer than the arm (a tool given in millimetres is 1000 times
    too long): the arm's length is the sum of the offsets from its first joint to its tip."""
    model = kin.model
    frame = model.frames[frame_id(model, kin.tip)]
    arm = sum(
        float(np.linalg.norm(model.jointPlacements[j].translation)) for j in range(2, model.njoints)
    )
    arm += float(np.linalg.norm(frame.placement.translation))
    length = float(np.linalg.norm(tool[:3]))
    if arm <= 0 or length <= arm:
        return None
    return (
        f"the tool is {length:.4g} m long, longer than the arm ({arm:.3g} m from its first joint "
        f"to {kin.tip}): is it in millimetres? the tool is x,y,z in metres"
    )


def build_arm_model(
    full: Any,
    *,
    name: str,
    tip: str | None,
    joints: Sequence[str] | None = None,
    fixed: Mapping[str, float] | None = None,
    mimic: Sequence[str] = (),
    length: float,
    label: str,
    urdf: Path | None = None,
    package_dirs: tuple[Path, ...] = (),
    xml: str | None = None,
    geometry: Any = None,
    format: str = "urdf",
    collision: Any = None,
    entry: RobotSpec | None = None,
    packages: PackageSearch | None = None,
    notes: Sequence[str] = (),
) -> ArmModel:
    """Run the steps of this module on a whole robot's Pinocchio model.

    Args:
        full: The whole robot's model (it is copied, never changed).
        name: The arm's name.
        tip: Tip frame, or ``None`` for the end of an unbranched robot.
        joints: Arm joints, or ``None`` for the chain from the root to the tip.
        fixed: Values [rad or m] for the joints held still by the model.
        mimic: Joints that mimic another one.
        length: Range [m] of prismatic joints without limits (the task's L).
        label: How messages name the model (a file name).
        urdf: The file it came from, if any.
        package_dirs: Folders that resolve ``package://`` mesh URIs.
        xml: URDF text, if any.
        geometry: A visual geometry model, if given.
        format: ``"urdf"``, ``"xacro"``, ``"mjcf"`` or ``"pinocchio"``.
        collision: A collision geometry model of ``full``, if given.
        entry: The registry-format entry it was loaded from, if any.
        packages: Where the description's ROS packages are.
        notes: Notes of the loading.

    Raises:
        ModelError, FrameNotFoundError, JointNotFoundError, InvalidInputError: see the steps.
    """
    full = full.copy()
    if full.nv == 0:
        raise ModelError(f"{label} has no movable joints; ftarm needs an arm")
    if tip is None:
        tip = default_tip(full, label)
    if not full.existFrame(tip):
        raise FrameNotFoundError(
            f"frame {tip!r} does not exist in {label}; "
            f"{suggest(tip, [f.name for f in full.frames], limit=15)}"
        )
    arm_joints = select_joints(full, tip, joints, mimic=mimic, label=label)
    q_ref, fixed_ids = reference_configuration(full, arm_joints, fixed or {}, label)
    model = reduce_model(full, fixed_ids, q_ref, arm_joints, label)
    prismatic, continuous, lower, upper = joint_limits(model, length)
    return ArmModel(
        name=name,
        urdf=urdf,
        package_dirs=package_dirs,
        model=model,
        full_model=full,
        full_q=_read_only(q_ref),
        tip=tip,
        joint_names=arm_joints,
        fixed=MappingProxyType({full.names[j]: _joint_value(full, q_ref, j) for j in fixed_ids}),
        prismatic=_read_only(prismatic),
        continuous=_read_only(continuous),
        lower=_read_only(lower),
        upper=_read_only(upper),
        xml=xml,
        geometry=geometry,
        format=format,
        collision=collision,
        entry=entry,
        packages=packages,
        notes=tuple(notes),
    )
