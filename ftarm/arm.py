"""Arms: a URDF loaded with Pinocchio, reduced to the joints of one chain, with a task space.

In ftarm a configuration ``q`` has one value per arm joint, in :attr:`Arm.joint_names` order
(root to tip): an angle [rad] for revolute and continuous joints, a displacement [m] for
prismatic ones. Continuous joints, which Pinocchio stores as ``(cos, sin)``, are converted
inside. Every other joint of the URDF is locked (``pin.buildReducedModel``) at a stated value.
The base is fixed to the world: a URDF's root link never floats here, and a ``floating`` or
``planar`` joint inside the URDF is locked at its neutral placement. ``<mimic>`` joints are
never arm joints: they are locked with the other non-arm joints (Pinocchio reads them as
independent joints).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ftarm.exceptions import (
    FrameNotFoundError,
    InvalidInputError,
    JointNotFoundError,
    ModelError,
    suggest,
)
from ftarm.registry import RobotSpec, get_spec, registry
from ftarm.tasks import TaskSpace, resolve_task
from ftarm.urdf import read_urdf

#: Tolerance [rad or m] when checking a configuration against the joint limits.
LIMIT_TOL = 1e-9

#: Default characteristic length [m] for a URDF that is not in the registry.
DEFAULT_LENGTH = 0.5


@dataclass(frozen=True)
class ArmModel:
    """The kinematic model of an arm, independent of the task space.

    Its arrays are read-only and its mappings are :class:`types.MappingProxyType`: a model is
    cached and shared by every :func:`load_arm` of the same arm (each gets its own copy of the
    Pinocchio models).

    Attributes:
        name: Registry name, or the URDF's file stem.
        urdf: Path of the URDF file.
        package_dirs: Folders that resolve ``package://`` mesh URIs.
        model: The reduced Pinocchio model (arm joints only).
        full_model: The Pinocchio model of the whole URDF.
        full_q: Configuration of ``full_model`` holding the locked joints' values.
        tip: Tip frame name.
        joint_names: Arm joints, root to tip.
        locked: Values of the locked joints [rad or m].
        prismatic: Which arm joints are prismatic.
        continuous: Which arm joints are continuous (no limits; two Pinocchio coordinates).
        lower: Lower limits [rad or m]; ``-pi`` for continuous joints.
        upper: Upper limits [rad or m]; ``pi`` for continuous joints.
        poses: Named poses.
        description: One line.
        default_task: Task used when none is given.
        default_length: Characteristic length used when none is given [m].
    """

    name: str
    urdf: Path
    package_dirs: tuple[Path, ...]
    model: Any
    full_model: Any
    full_q: NDArray[np.float64]
    tip: str
    joint_names: tuple[str, ...]
    locked: Mapping[str, float]
    prismatic: NDArray[np.bool_]
    continuous: NDArray[np.bool_]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    poses: Mapping[str, tuple[float, ...]]
    description: str
    default_task: str
    default_length: float


class Arm:
    """An arm with a task space: Jacobians, forward kinematics and configuration checks.

    Build one with :func:`load_arm`. An ``Arm`` owns a Pinocchio ``Data`` and is not
    thread-safe; use one per thread.
    """

    def __init__(self, kin: ArmModel, task: TaskSpace) -> None:
        self.kin = kin
        self.task = task
        self._data = kin.model.createData()
        self._tip_id = frame_id(kin.model, kin.tip)
        joints = [kin.model.joints[i] for i in range(1, kin.model.njoints)]
        self._idx_q = np.array([j.idx_q for j in joints])
        self._nq = np.array([j.nq for j in joints])
        self._chain = _chain_arrays(kin.model, self._tip_id)

    # -- identity -----------------------------------------------------------------------
    @property
    def name(self) -> str:
        """Registry name or URDF file stem."""
        return self.kin.name

    @property
    def tip(self) -> str:
        """Tip frame name."""
        return self.kin.tip

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Arm joints, root to tip: the order of ``q`` and of the Jacobian's columns."""
        return self.kin.joint_names

    @property
    def n(self) -> int:
        """Number of arm joints."""
        return len(self.kin.joint_names)

    @property
    def m(self) -> int:
        """Task-space dimension."""
        return self.task.m

    @property
    def length(self) -> float:
        """Characteristic length ``L`` [m] of the task."""
        return self.task.length

    @property
    def lower(self) -> NDArray[np.float64]:
        """Lower joint limits [rad or m] (``-pi`` for continuous joints)."""
        return self.kin.lower.copy()

    @property
    def upper(self) -> NDArray[np.float64]:
        """Upper joint limits [rad or m] (``pi`` for continuous joints)."""
        return self.kin.upper.copy()

    @property
    def poses(self) -> dict[str, tuple[float, ...]]:
        """Named poses [rad or m]."""
        return dict(self.kin.poses)

    def with_task(self, task: str | None = None, length: float | None = None) -> Arm:
        """The same arm with another task space (the model is shared)."""
        return Arm(
            self.kin,
            resolve_task(
                self.task.name if task is None else task,
                self.task.length if length is None else length,
            ),
        )

    def info(self) -> dict[str, Any]:
        """The identity keys of every JSON output: robot, tip, task, length, joint names."""
        return {
            "robot": self.name,
            "tip": self.tip,
            "task": self.task.name,
            "task_rows": list(self.task.row_names),
            "length": self.task.length,
            "joint_names": list(self.joint_names),
        }

    # -- configurations -------------------------------------------------------------------
    def pose(self, name: str) -> NDArray[np.float64]:
        """A named pose as a configuration.

        Raises:
            InvalidInputError: for an unknown pose name, listing the valid ones.
        """
        if name not in self.kin.poses:
            raise InvalidInputError(
                f"{self.name} has no pose {name!r}; {suggest(name, self.kin.poses)}"
            )
        return np.array(self.kin.poses[name], dtype=float)

    def check_q(self, q: ArrayLike, *, within_limits: bool = True) -> NDArray[np.float64]:
        """Validate a configuration.

        Args:
            q: One value per arm joint [rad or m].
            within_limits: Also require it inside the joint limits (tolerance 1e-9).

        Returns:
            ``q`` as a float array of shape ``(n,)``.

        Raises:
            InvalidInputError: for a wrong length, NaN or inf, or a value outside the limits.
        """
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInputError(f"q must be {self.n} numbers, got {q!r}") from None
        if arr.shape != (self.n,):
            raise InvalidInputError(
                f"q must have {self.n} values, one per joint of {self.name} "
                f"({', '.join(self.joint_names)}), got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidInputError("q contains NaN or inf")
        if within_limits:
            bad = np.flatnonzero(
                ~self.kin.continuous
                & ((arr < self.kin.lower - LIMIT_TOL) | (arr > self.kin.upper + LIMIT_TOL))
            )
            if bad.size:
                i = int(bad[0])
                unit = "m" if self.kin.prismatic[i] else "rad"
                raise InvalidInputError(
                    f"q[{i}] ({self.joint_names[i]}) = {arr[i]:.6g} {unit} is outside its limits "
                    f"[{self.kin.lower[i]:.6g}, {self.kin.upper[i]:.6g}]; move it inside or pass "
                    "--allow-outside-limits"
                )
        return arr

    def check_trajectory(self, Q: ArrayLike, *, within_limits: bool = True) -> NDArray[np.float64]:
        """Validate configurations of shape ``(N, n)``; same rules as :meth:`check_q`."""
        arr = self._shape_Q(Q)
        for row in arr:
            self.check_q(row, within_limits=within_limits)
        return arr

    def to_pinocchio(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pinocchio configuration (``nq`` values) of an ftarm configuration ``(n,)``."""
        out = np.empty(self.kin.model.nq)
        for value, iq, nq in zip(q, self._idx_q, self._nq, strict=True):
            if nq == 1:
                out[iq] = value
            else:
                out[iq] = math.cos(value)
                out[iq + 1] = math.sin(value)
        return out

    def from_pinocchio(self, q_pin: NDArray[np.float64]) -> NDArray[np.float64]:
        """ftarm configuration ``(n,)`` of a Pinocchio configuration."""
        return np.array(
            [
                q_pin[iq] if nq == 1 else math.atan2(q_pin[iq + 1], q_pin[iq])
                for iq, nq in zip(self._idx_q, self._nq, strict=True)
            ]
        )

    def sample(self, count: int, seed: int | None = 0) -> NDArray[np.float64]:
        """Quasi-random (scrambled Sobol) configurations within the joint limits.

        Args:
            count: Number of configurations.
            seed: Seed of the scrambling.

        Returns:
            Array of shape ``(count, n)`` [rad or m].
        """
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
            raise InvalidInputError(
                f"the number of samples must be a positive integer, got {count!r}"
            )
        return SobolPoints(self.n, seed).draw(int(count), self.kin.lower, self.kin.upper)

    # -- kinematics --------------------------------------------------------------------------
    def _shape_q(self, q: ArrayLike) -> NDArray[np.float64]:
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.n,):
            raise InvalidInputError(
                f"q must have {self.n} values, one per joint of {self.name}, got shape {arr.shape}"
            )
        return arr

    def _shape_Q(self, Q: ArrayLike) -> NDArray[np.float64]:
        arr = np.asarray(Q, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != self.n:
            raise InvalidInputError(
                f"configurations must have shape (N, {self.n}) for {self.name}, got {arr.shape}"
            )
        return arr

    def spatial_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Tip frame Jacobian, ``(6, n)``, in ``LOCAL_WORLD_ALIGNED`` ([m/s], [rad/s] per unit)."""
        qp = self.to_pinocchio(self._shape_q(q))
        J = pin.computeFrameJacobian(
            self.kin.model, self._data, qp, self._tip_id, pin.LOCAL_WORLD_ALIGNED
        )
        return np.array(J, dtype=float).reshape(6, self.n)

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Task Jacobian at ``q``, shape ``(m, n)``, unitless (see :mod:`ftarm.tasks`)."""
        return self.task.apply(self.spatial_jacobian(q), self.kin.prismatic)

    def spatial_jacobians(self, Q: ArrayLike) -> NDArray[np.float64]:
        """Tip frame Jacobians for configurations ``(N, n)``, shape ``(N, 6, n)``.

        Revolute and prismatic chains use the compiled forward kinematics of
        :mod:`ftarm._kernel` (checked against Pinocchio when the arm is built); other joint
        types fall back to one Pinocchio call per pose.
        """
        Q = self._shape_Q(Q)
        if self._chain is not None:
            from ftarm._kernel import chain_jacobians

            return chain_jacobians(np.ascontiguousarray(Q), *self._chain)
        return self._pinocchio_jacobians(Q)

    def _pinocchio_jacobians(self, Q: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.empty((Q.shape[0], 6, self.n))
        model, data, tip = self.kin.model, self._data, self._tip_id
        frame = pin.LOCAL_WORLD_ALIGNED
        simple = bool(np.all(self._nq == 1))
        for i, q in enumerate(Q):
            qp = q if simple else self.to_pinocchio(q)
            out[i] = pin.computeFrameJacobian(model, data, qp, tip, frame)
        return out

    def jacobians(self, Q: ArrayLike) -> NDArray[np.float64]:
        """Task Jacobians for configurations ``(N, n)``, shape ``(N, m, n)``."""
        return self.task.apply(self.spatial_jacobians(Q), self.kin.prismatic)

    def jacobian_derivatives(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Task Jacobian at ``q`` and its derivatives with respect to each joint.

        Returns:
            ``(J (m, n), dJ (n, m, n))`` with ``dJ[j] = dJ/dq_j`` (per rad or m of joint j).
        """
        from ftarm.kinematics import spatial_jacobian_derivatives

        J6 = self.spatial_jacobian(q)
        dJ6 = spatial_jacobian_derivatives(J6)
        return (
            self.task.apply(J6, self.kin.prismatic),
            self.task.apply(dJ6, self.kin.prismatic),
        )

    def tip_pose(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Tip frame rotation ``(3, 3)`` and position ``(3,)`` [m] in the world frame."""
        qp = self.to_pinocchio(self._shape_q(q))
        pin.framesForwardKinematics(self.kin.model, self._data, qp)
        placement = self._data.oMf[self._tip_id]
        return np.array(placement.rotation), np.array(placement.translation)

    def __repr__(self) -> str:
        return (
            f"Arm({self.name!r}, n={self.n}, tip={self.tip!r}, task={self.task.name!r}, "
            f"m={self.m}, length={self.task.length} m)"
        )


class SobolPoints:
    """A scrambled Sobol sequence in a box, drawn in chunks (the sequence continues)."""

    def __init__(self, dim: int, seed: int | None) -> None:
        from scipy.stats import qmc

        self._sobol = qmc.Sobol(d=dim, scramble=True, seed=seed)

    def draw(
        self, count: int, lower: NDArray[np.float64], upper: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The next ``count`` points, scaled to ``[lower, upper]``."""
        import warnings

        with warnings.catch_warnings():
            # Balance is only exact for powers of two; partial chunks are fine for audits.
            warnings.simplefilter("ignore", UserWarning)
            u = self._sobol.random(count)
        return lower + u * (upper - lower)


_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _chain_arrays(model: Any, tip_id: int) -> tuple[NDArray[Any], ...] | None:
    """Placements, axes and joint kinds of a revolute/prismatic chain, or None.

    Returns the arguments of :func:`ftarm._kernel.chain_jacobians` after the kinematic
    parameters, or ``None`` when a joint type is not covered (Pinocchio is used then).
    """
    n = model.njoints - 1
    if model.frames[tip_id].parentJoint != n or any(
        model.parents[i] != i - 1 for i in range(1, n + 1)
    ):
        return None
    place_R = np.empty((n, 3, 3))
    place_p = np.empty((n, 3))
    axis = np.empty((n, 3))
    prismatic = np.zeros(n, dtype=np.bool_)
    for i in range(1, n + 1):
        joint = model.joints[i]
        kind = joint.shortname().removeprefix("JointModel")
        if kind in ("RX", "RY", "RZ", "RUBX", "RUBY", "RUBZ", "PX", "PY", "PZ"):
            axis[i - 1] = _AXES[kind[-1]]
        elif kind in ("RevoluteUnaligned", "RevoluteUnboundedUnaligned", "PrismaticUnaligned"):
            axis[i - 1] = np.asarray(joint.extract().axis, dtype=float)
        else:
            return None
        prismatic[i - 1] = kind.startswith("P")
        placement = model.jointPlacements[i]
        place_R[i - 1] = placement.rotation
        place_p[i - 1] = placement.translation
    tip = model.frames[tip_id].placement
    return (
        place_R,
        place_p,
        axis,
        prismatic,
        np.array(tip.rotation, dtype=float),
        np.array(tip.translation, dtype=float),
    )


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


def _joint_value(model: Any, q: NDArray[np.float64], jid: int) -> float:
    """Value [rad or m] of joint ``jid`` in a Pinocchio configuration (angle of (cos, sin))."""
    joint = model.joints[jid]
    if joint.nq == 2:
        return math.atan2(q[joint.idx_q + 1], q[joint.idx_q])
    return float(q[joint.idx_q])


def _looks_like_path(value: str) -> bool:
    return value.endswith((".urdf", ".xml")) or os.sep in value or Path(value).exists()


def _chain(model: Any, frame_id: int) -> list[int]:
    jid = model.frames[frame_id].parentJoint
    chain = []
    while jid > 0:
        chain.append(jid)
        jid = model.parents[jid]
    return chain[::-1]


def _default_tip(model: Any, path: Path) -> str:
    children: dict[int, int] = {}
    for jid in range(1, model.njoints):
        children[model.parents[jid]] = children.get(model.parents[jid], 0) + 1
    if any(count > 1 for count in children.values()):
        ends = sorted(
            f.name
            for f in model.frames
            if f.type == pin.FrameType.BODY and children.get(f.parentJoint, 0) == 0
        )
        raise ModelError(
            f"{path.name} is a branched robot: give the tip frame with --tip FRAME "
            f"(frames at the branch ends: {', '.join(ends[:12])})"
        )
    last = model.njoints - 1
    bodies = [f.name for f in model.frames if f.parentJoint == last]
    return bodies[-1]


def _build(
    spec_name: str,
    urdf: Path,
    package_dirs: tuple[Path, ...],
    tip: str | None,
    joints: Sequence[str] | None,
    locked: Mapping[str, float],
    poses: Mapping[str, Sequence[float]],
    description: str,
    task: str,
    length: float,
) -> ArmModel:
    text = read_urdf(urdf)
    try:
        full = pin.buildModelFromXML(text.xml)
    except Exception as exc:  # Pinocchio raises RuntimeError/ValueError with its own text
        raise ModelError(f"Pinocchio cannot build a model from {urdf}: {exc}") from None
    names = list(full.names)[1:]
    if full.nv == 0:
        raise ModelError(f"{urdf} has no movable joints; ftarm needs an arm")
    if tip is None:
        tip = _default_tip(full, urdf)
    if not full.existFrame(tip):
        raise FrameNotFoundError(
            f"frame {tip!r} does not exist in {urdf.name}; "
            f"{suggest(tip, [f.name for f in full.frames], limit=15)}"
        )
    chain = _chain(full, frame_id(full, tip))
    chain_names = [full.names[j] for j in chain]
    multi = {full.names[j] for j in chain if full.joints[j].nv != 1}  # floating, planar
    if joints is None:
        arm_joints = [n for n in chain_names if n not in text.mimic and n not in multi]
    else:
        for name in joints:
            if name not in names:
                raise JointNotFoundError(
                    f"joint {name!r} is not a movable joint of {urdf.name}; {suggest(name, names)}"
                )
            if name not in chain_names:
                raise JointNotFoundError(
                    f"joint {name!r} is not on the chain from the root to {tip!r}; joints on "
                    f"that chain: {', '.join(chain_names) or 'none'}"
                )
            if name in multi:
                raise ModelError(
                    f"joint {name!r} is a floating or planar joint; ftarm measures arms on a "
                    "fixed base and locks it at its neutral placement"
                )
            if name in text.mimic:
                raise ModelError(
                    f"joint {name!r} mimics another joint and cannot be an arm joint; ftarm locks "
                    "mimic joints with the other non-arm joints"
                )
        if len(set(joints)) != len(joints):
            raise InvalidInputError("the joint list names a joint twice")
        arm_joints = [n for n in chain_names if n in set(joints)]
    if not arm_joints:
        raise ModelError(f"there are no movable joints on the chain from the root to {tip!r}")
    for name in locked:
        if name not in names:
            raise JointNotFoundError(
                f"locked joint {name!r} is not a movable joint of {urdf.name}; "
                f"{suggest(name, names)}"
            )
    q_ref = pin.neutral(full)
    lock_ids = []
    for jid in range(1, full.njoints):
        name = full.names[jid]
        if name in arm_joints:
            continue
        joint = full.joints[jid]
        lo = full.lowerPositionLimit[joint.idx_q]
        hi = full.upperPositionLimit[joint.idx_q]
        value = float(locked.get(name, min(max(0.0, lo), hi) if joint.nq == 1 else 0.0))
        if joint.nq == 1:
            if not lo - LIMIT_TOL <= value <= hi + LIMIT_TOL:
                raise InvalidInputError(
                    f"locked joint {name!r} = {value} is outside its limits [{lo:.6g}, {hi:.6g}]"
                )
            q_ref[joint.idx_q] = value
        elif joint.nq == 2:
            q_ref[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
        elif name in locked:
            raise ModelError(
                f"joint {name!r} has {joint.nq} coordinates (a floating or planar joint); it is "
                "locked at its neutral placement and cannot take a value in [locked]"
            )
        # floating and planar joints stay at their neutral placement (pin.neutral)
        lock_ids.append(jid)
    model = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full.copy()
    if list(model.names)[1:] != arm_joints:
        raise ModelError(f"reducing {urdf.name} to {arm_joints} gave {list(model.names)[1:]}")
    joints_r = [model.joints[i] for i in range(1, model.njoints)]
    kinds = [j.shortname() for j in joints_r]
    for name, kind, joint in zip(arm_joints, kinds, joints_r, strict=True):
        if joint.nv != 1:
            raise ModelError(f"joint {name!r} ({kind}) has {joint.nv} degrees of freedom")
    prismatic = np.array(["Prismatic" in k or k.startswith("JointModelP") for k in kinds])
    continuous = np.array([j.nq == 2 for j in joints_r])
    idx_q = [j.idx_q for j in joints_r]
    lower = np.where(continuous, -math.pi, model.lowerPositionLimit[idx_q])
    upper = np.where(continuous, math.pi, model.upperPositionLimit[idx_q])
    # URDFs without limits give +-1.79e308; sample such joints over one turn (or +-L metres).
    huge = np.abs(lower) > 1e6
    lower[huge] = np.where(prismatic[huge], -length, -math.pi)
    huge = np.abs(upper) > 1e6
    upper[huge] = np.where(prismatic[huge], length, math.pi)
    n = len(arm_joints)
    named: dict[str, tuple[float, ...]] = {}
    for pose_name, values in poses.items():
        if len(values) != n:
            raise ModelError(f"pose {pose_name!r} of {spec_name} has {len(values)} values, not {n}")
        named[pose_name] = tuple(float(v) for v in values)
    zero = np.zeros(n)
    if "zero" not in named and np.all((zero >= lower) & (zero <= upper)):
        named["zero"] = tuple(zero)
    named.setdefault("middle", tuple(0.5 * (lower + upper)))
    resolve_task(task, length)  # fail early on a bad default
    for array in (q_ref, prismatic, continuous, lower, upper):
        array.flags.writeable = False  # models are cached and shared: nothing may change them
    return ArmModel(
        name=spec_name,
        urdf=urdf,
        package_dirs=package_dirs,
        model=model,
        full_model=full,
        full_q=q_ref,
        tip=tip,
        joint_names=tuple(arm_joints),
        locked=MappingProxyType({full.names[j]: _joint_value(full, q_ref, j) for j in lock_ids}),
        prismatic=prismatic,
        continuous=continuous,
        lower=lower,
        upper=upper,
        poses=MappingProxyType(named),
        description=description,
        default_task=task,
        default_length=length,
    )


def load_arm(
    name_or_path: str | os.PathLike[str],
    *,
    tip: str | None = None,
    joints: Sequence[str] | None = None,
    task: str | None = None,
    length: float | None = None,
    locked: Mapping[str, float] | None = None,
) -> Arm:
    """Load an arm from the registry or from any URDF file.

    Args:
        name_or_path: A registry name (``ftarm robots`` lists them) or a URDF file path.
        tip: Tip frame (default: the registry's, or the end of an unbranched URDF).
        joints: Arm joints (default: the registry's, or every movable joint on the chain
            from the root to the tip). Other joints are locked.
        task: Task space name or row list (default: the registry's, or ``"pose"``).
        length: Characteristic length ``L`` [m] (default: the registry's, or 0.5).
        locked: Values [rad or m] for locked joints (default: the registry's, or 0 moved
            inside the joint's limits).

    Returns:
        The :class:`Arm`.

    Raises:
        RobotNotFoundError: for an unknown name that is not a file.
        ModelError: for a URDF ftarm cannot use (the message says why).
        FrameNotFoundError: for an unknown tip frame.
        JointNotFoundError: for unknown joints or joints off the chain to the tip.
        InvalidInputError: for a bad task or length.
    """
    key = os.fspath(name_or_path)
    spec: RobotSpec | None = registry().get(key)
    if spec is None and not _looks_like_path(key):
        spec = get_spec(key)  # raises RobotNotFoundError with suggestions
    if spec is not None:
        kin = _cached_model(
            spec.name,
            spec.tip if tip is None else tip,
            tuple(joints) if joints is not None else spec.joints,
            tuple(sorted({**spec.locked, **(locked or {})}.items())),
        )
        task_space = resolve_task(
            spec.task if task is None else task, spec.length if length is None else length
        )
        return Arm(kin, task_space)
    path = Path(key)
    kin = _build(
        path.stem,
        path,
        (path.resolve().parent,),
        tip,
        joints,
        locked or {},
        {},
        f"URDF {path.name}",
        "pose" if task is None else task,
        DEFAULT_LENGTH if length is None else length,
    )
    return Arm(
        kin,
        resolve_task(
            "pose" if task is None else task, DEFAULT_LENGTH if length is None else length
        ),
    )


_MODELS: dict[tuple[Any, ...], ArmModel] = {}


def _cached_model(
    name: str, tip: str, joints: tuple[str, ...], locked: tuple[tuple[str, float], ...]
) -> ArmModel:
    key = (name, tip, joints, locked)
    if key not in _MODELS:
        spec = get_spec(name)
        _MODELS[key] = _build(
            name,
            spec.urdf,
            spec.package_dirs,
            tip,
            joints,
            dict(locked),
            spec.poses if joints == spec.joints else {},
            spec.description,
            spec.task,
            spec.length,
        )
    # The arrays and mappings are read-only; Pinocchio's models are not, so each caller gets
    # its own copy of them and nothing it does reaches the next load_arm.
    cached = _MODELS[key]
    return dataclasses.replace(
        cached, model=cached.model.copy(), full_model=cached.full_model.copy()
    )
