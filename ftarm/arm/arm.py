"""Arms: a URDF loaded with Pinocchio, reduced to the joints of one chain, with a task space.

In ftarm a configuration ``q`` has one value per arm joint, in :attr:`Arm.joint_names` order
(root to tip): an angle [rad] for revolute and continuous joints, a displacement [m] for
prismatic ones. Continuous joints, which Pinocchio stores as ``(cos, sin)``, are converted
inside. Every other joint of the robot is held fixed (``pin.buildReducedModel``) at a stated
value. The base is fixed to the world: a URDF's root link never floats here, and a ``floating``
or ``planar`` joint inside the URDF is held at its neutral placement. ``<mimic>`` joints are
never arm joints: they are held fixed with the other non-arm joints (Pinocchio reads them as
independent joints).

An arm comes from a registry name or a description file (:func:`load_arm`: URDF, xacro,
MJCF), or from a Pinocchio model the caller already has (:meth:`Arm.from_pinocchio`). The
steps that turn a whole robot into an arm are in :mod:`ftarm.arm.model`.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ftarm._kernels import Method, use_compiled
from ftarm.arm.model import (
    LIMIT_TOL,
    ArmDefaults,
    ArmModel,
    attach_tool,
    build_arm_model,
    frame_id,
    named_poses,
)
from ftarm.arm.registry import RobotSpec, get_spec, registry, spec_beside
from ftarm.arm.sampling import SobolPoints
from ftarm.arm.tasks import TaskSpace, resolve_task
from ftarm.checks import is_count
from ftarm.description.packages import PackageSearch
from ftarm.description.sources import read_description
from ftarm.exceptions import InvalidInputError, OutsideLimitsError, suggest

__all__ = [
    "DEFAULT_LENGTH",
    "DEFAULT_TASK",
    "LIMIT_TOL",
    "Arm",
    "ArmDefaults",
    "ArmModel",
    "SobolPoints",
    "frame_id",
    "load_arm",
]

#: Default characteristic length [m] for an arm that is not in the registry.
DEFAULT_LENGTH = 0.5

#: Default task for an arm that is not in the registry.
DEFAULT_TASK = "pose"


class Arm:
    """An arm with a task space: Jacobians, forward kinematics and configuration checks.

    Build one with :func:`load_arm` (a registry name or a description file) or
    :meth:`Arm.from_pinocchio` (a model you hold). An ``Arm`` owns a Pinocchio ``Data`` and
    is not thread-safe; use one per thread.

    Args:
        kin: The kinematic model.
        task: The task space.
        defaults: Named poses and defaults (default: only the derived ``zero`` and
            ``middle`` poses).
    """

    def __init__(self, kin: ArmModel, task: TaskSpace, defaults: ArmDefaults | None = None) -> None:
        self.kin = kin
        self.task = task
        if defaults is None:
            defaults = ArmDefaults(
                poses=named_poses({}, kin.lower, kin.upper, kin.name),
                description=kin.name,
                task=task.name,
                length=task.length,
            )
        self.defaults = defaults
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
    def notes(self) -> tuple[str, ...]:
        """What loading the description found worth telling, one line each (a ROS package
        found under another folder name)."""
        return self.kin.notes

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
        return dict(self.defaults.poses)

    def with_task(self, task: str | None = None, length: float | None = None) -> Arm:
        """The same arm with another task space (the model is shared)."""
        return Arm(
            self.kin,
            resolve_task(
                self.task.name if task is None else task,
                self.task.length if length is None else length,
            ),
            self.defaults,
        )

    def with_tool(self, tool: Sequence[float]) -> Arm:
        """The same arm with a tool on its tip: ``(x, y, z[, roll, pitch, yaw])`` [m, rad], a
        fixed transform from the tip frame, in the tip frame. The tool point is the new tip
        (:data:`~ftarm.arm.model.TOOL_FRAME`); the collision model tests it as a 5 mm capsule
        from the tip frame to the tool point (:func:`ftarm.cell.collision.add_tool_geometry`).

        Raises:
            InvalidInputError: for a bad ``tool``.
        """
        return Arm(attach_tool(self.kin, tool), self.task, self.defaults)

    @classmethod
    def from_pinocchio(
        cls,
        model: Any,
        tip: str | None = None,
        *,
        joints: Sequence[str] | None = None,
        fixed: Mapping[str, float] | None = None,
        geometry: Any = None,
        collision: Any = None,
        task: str = DEFAULT_TASK,
        length: float = DEFAULT_LENGTH,
        name: str | None = None,
        poses: Mapping[str, Sequence[float]] | None = None,
    ) -> Arm:
        """An arm from a Pinocchio model you already hold (pink, mink, pyroboplan users).

        The model is copied, never changed; its root is fixed to the world as in a URDF.

        Args:
            model: A ``pin.Model`` of the whole robot, or a ``pin.RobotWrapper`` (its
                ``visual_model`` then becomes the geometry, its ``collision_model`` the
                collision geometry).
            tip: Tip frame name (default: the last body of an unbranched model).
            joints: Arm joints (default: every 1-DOF joint on the chain to the tip).
            fixed: Values [rad or m] the other joints are held at (default: 0 moved inside
                the joint's limits).
            geometry: The visual ``pin.GeometryModel``, for :mod:`ftarm.viewer`.
            collision: The collision ``pin.GeometryModel`` of ``model``: the self-collision
                and cell checks of the pose search, the audits and the maps use it. Without
                one, every result says its collisions were ``"not checked"``.
            task: Task space name or row list.
            length: Characteristic length ``L`` [m].
            name: The arm's name (default: ``model.name``).
            poses: Named poses, one value per arm joint [rad or m].

        Returns:
            The :class:`Arm`.

        Raises:
            ModelError, FrameNotFoundError, JointNotFoundError, InvalidInputError: as
            :func:`load_arm`.

        Example:
            >>> import pinocchio as pin, ftarm
            >>> from ftarm.arm.registry import get_spec
            >>> model = pin.buildModelFromUrdf(str(get_spec("panda").urdf))
            >>> arm = ftarm.Arm.from_pinocchio(model, "panda_hand_tcp")
            >>> arm.n, arm.m
            (7, 6)
        """
        if hasattr(model, "model") and not isinstance(model, pin.Model):  # a RobotWrapper
            if geometry is None:
                geometry = getattr(model, "visual_model", None)
            if collision is None:
                collision = getattr(model, "collision_model", None)
            model = model.model
        if not isinstance(model, pin.Model):
            kind = type(model).__name__
            raise InvalidInputError(
                f"from_pinocchio needs a pin.Model or a pin.RobotWrapper, got {kind}"
            )
        if collision is not None and not isinstance(collision, pin.GeometryModel):
            kind = type(collision).__name__
            raise InvalidInputError(
                f"`collision` must be a pin.GeometryModel (a RobotWrapper's collision_model), "
                f"got {kind}"
            )
        label = name or model.name or "the model"
        task_space = resolve_task(task, length)
        kin = build_arm_model(
            model,
            name=label,
            tip=tip,
            joints=joints,
            fixed=fixed,
            length=task_space.length,
            label=label,
            geometry=geometry,
            format="pinocchio",
            collision=collision,
        )
        defaults = ArmDefaults(
            poses=named_poses(poses or {}, kin.lower, kin.upper, label),
            description=f"Pinocchio model {label}",
            task=task_space.name,
            length=task_space.length,
        )
        return cls(kin, task_space, defaults)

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
        if name not in self.defaults.poses:
            raise InvalidInputError(
                f"{self.name} has no pose {name!r}; {suggest(name, self.defaults.poses)}"
            )
        return np.array(self.defaults.poses[name], dtype=float)

    def check_q(self, q: ArrayLike, *, within_limits: bool = True) -> NDArray[np.float64]:
        """Validate a configuration.

        Args:
            q: One value per arm joint [rad or m].
            within_limits: Also require it inside the joint limits (tolerance 1e-9).

        Returns:
            ``q`` as a float array of shape ``(n,)``.

        Raises:
            InvalidInputError: for a wrong length, NaN or inf.
            OutsideLimitsError: for a value outside the limits (it carries the joint, the
                value and the bounds).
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
                raise OutsideLimitsError(
                    self.joint_names[i],
                    i,
                    float(arr[i]),
                    float(self.kin.lower[i]),
                    float(self.kin.upper[i]),
                    unit,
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

    def q_from_pinocchio(self, q_pin: NDArray[np.float64]) -> NDArray[np.float64]:
        """ftarm configuration ``(n,)`` of a Pinocchio configuration (the inverse of
        :meth:`to_pinocchio`)."""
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
        if not is_count(count, 1):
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
        """Task Jacobian at ``q``, shape ``(m, n)``, unitless (see :mod:`ftarm.arm.tasks`)."""
        return self.task.apply(self.spatial_jacobian(q), self.kin.prismatic)

    def spatial_jacobians(self, Q: ArrayLike, *, method: Method = "auto") -> NDArray[np.float64]:
        """Tip frame Jacobians for configurations ``(N, n)``, shape ``(N, 6, n)``.

        Batches of revolute and prismatic chains use the compiled forward kinematics of
        :mod:`ftarm._kernels.chain` (tested against Pinocchio); small batches (below
        :data:`ftarm._kernels.SMALL_BATCH` poses) and other joint types take one Pinocchio
        call per pose. ``method`` is ``"auto"``, ``"compiled"`` or ``"direct"``
        (:data:`ftarm._kernels.Method`).
        """
        Q = self._shape_Q(Q)
        if self._chain is not None and use_compiled(method, Q.shape[0]):
            from ftarm._kernels.chain import chain_jacobians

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

    def jacobians(self, Q: ArrayLike, *, method: Method = "auto") -> NDArray[np.float64]:
        """Task Jacobians for configurations ``(N, n)``, shape ``(N, m, n)`` (``method`` as
        in :meth:`spatial_jacobians`)."""
        return self.task.apply(self.spatial_jacobians(Q, method=method), self.kin.prismatic)

    def jacobian_derivatives(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Task Jacobian at ``q`` and its derivatives with respect to each joint.

        Returns:
            ``(J (m, n), dJ (n, m, n))`` with ``dJ[j] = dJ/dq_j`` (per rad or m of joint j).
        """
        from ftarm.measures.kinematics import spatial_jacobian_derivatives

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

    def tip_kinematics(
        self, Q: ArrayLike, *, method: Method = "auto"
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Tip placements and Jacobians for configurations ``(N, n)``, in one pass.

        Returns:
            ``(R, p, J)``: tip rotations ``(N, 3, 3)`` and positions ``(N, 3)`` [m] in the
            world frame, and the tip frame Jacobians ``(N, 6, n)`` as
            :meth:`spatial_jacobians`. ``method`` as there; the compiled kernel runs on one
            thread (:func:`ftarm._kernels.chain.chain_kinematics`).
        """
        Q = self._shape_Q(Q)
        if self._chain is not None and use_compiled(method, Q.shape[0]):
            from ftarm._kernels.chain import chain_kinematics

            return chain_kinematics(np.ascontiguousarray(Q), *self._chain)
        rot = np.empty((Q.shape[0], 3, 3))
        pos = np.empty((Q.shape[0], 3))
        for i, q in enumerate(Q):
            rot[i], pos[i] = self.tip_pose(q)
        return rot, pos, self._pinocchio_jacobians(Q)

    def __repr__(self) -> str:
        return (
            f"Arm({self.name!r}, n={self.n}, tip={self.tip!r}, task={self.task.name!r}, "
            f"m={self.m}, length={self.task.length} m)"
        )


_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _chain_arrays(model: Any, tip_id: int) -> tuple[NDArray[Any], ...] | None:
    """Placements, axes and joint kinds of a revolute/prismatic chain, or None.

    Returns the arguments of :func:`ftarm._kernels.chain.chain_jacobians` after the kinematic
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
        np.ascontiguousarray(tip.rotation, dtype=float),
        np.ascontiguousarray(tip.translation, dtype=float),
    )


def load_arm(
    name_or_path: str | os.PathLike[str],
    *,
    tip: str | None = None,
    joints: Sequence[str] | None = None,
    task: str | None = None,
    length: float | None = None,
    fixed: Mapping[str, float] | None = None,
    format: str = "auto",
    xacro_args: Mapping[str, str] | None = None,
    packages: Mapping[str, str | os.PathLike[str]] | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] | None = None,
    tool: Sequence[float] | None = None,
) -> Arm:
    """Load an arm from the registry or from a URDF, xacro or MJCF file.

    Args:
        name_or_path: A registry name (``ftarm robots`` lists them) or a file path. A
            registry-format TOML file (such as the ``arm.toml`` of ``ftarm synthesize``) loads
            as that entry, and a URDF with such a TOML of the same stem beside it takes the
            TOML's tip, joints, task, length and named poses as defaults.
        tip: Tip frame (default: the registry's, or the end of an unbranched robot).
        joints: Arm joints (default: the registry's, or every movable joint on the chain
            from the root to the tip). Other joints are held fixed.
        task: Task space name or row list (default: the registry's, or ``"pose"``).
        length: Characteristic length ``L`` [m] (default: the registry's, or 0.5).
        fixed: Values [rad or m] for the joints held fixed (default: the registry's, or 0
            moved inside the joint's limits).
        format: ``"auto"`` (``.xacro`` files are xacro, others URDF), ``"urdf"``,
            ``"xacro"`` or ``"mjcf"``; only for files.
        xacro_args: ``name -> value`` arguments of a xacro file.
        packages: ``name -> folder`` of the ROS packages the file names (its
            ``package://NAME/...`` mesh URIs and xacro's ``$(find NAME)``), for a file.
        package_dirs: Folders that hold ROS packages (a workspace's ``src``), each found by
            its ``package.xml`` name or its folder name. After these come
            ``ROS_PACKAGE_PATH``, ``AMENT_PREFIX_PATH`` and the folders near the file
            (:mod:`ftarm.description.packages`).
        tool: A tool on the tip, ``(x, y, z[, roll, pitch, yaw])`` [m, rad] in the tip frame
            (default: the registry entry's ``tool``, or none): the tool point becomes the tip
            (see :meth:`Arm.with_tool`).

    Returns:
        The :class:`Arm`; :attr:`Arm.notes` says where a renamed package was found.

    Raises:
        RobotNotFoundError: for an unknown name that is not a file.
        ModelError: for a description ftarm cannot use (the message says why).
        FrameNotFoundError: for an unknown tip frame.
        JointNotFoundError: for unknown joints or joints off the chain to the tip.
        InvalidInputError: for a bad task or length.
    """
    arm = _load(name_or_path, tip, joints, task, length, fixed, format, xacro_args, packages,
                package_dirs)  # fmt: skip
    spec = arm.kin.entry
    if tool is None and spec is not None and spec.tool is not None:
        tool = spec.tool
    return arm if tool is None else arm.with_tool(tool)


def _load(
    name_or_path: str | os.PathLike[str],
    tip: str | None,
    joints: Sequence[str] | None,
    task: str | None,
    length: float | None,
    fixed: Mapping[str, float] | None,
    format: str,
    xacro_args: Mapping[str, str] | None,
    packages: Mapping[str, str | os.PathLike[str]] | None,
    package_dirs: Sequence[str | os.PathLike[str]] | None,
) -> Arm:
    """:func:`load_arm` without the tool."""
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise InvalidInputError(
            "load_arm takes a registry name or the path of a description file, got "
            f"{type(name_or_path).__name__} {name_or_path!r}"[:200],
            parameter="name_or_path",
        )
    key = os.fspath(name_or_path)
    spec: RobotSpec | None = registry().get(key) if format == "auto" else None
    if spec is None and format == "auto" and not _looks_like_path(key):
        spec = get_spec(key)  # raises RobotNotFoundError with suggestions
    if spec is not None:
        return _registry_arm(spec, tip, joints, task, length, fixed)
    beside = spec_beside(Path(key)) if format == "auto" and Path(key).is_file() else None
    if beside is not None:  # a registry-format TOML, or a URDF with its TOML beside it
        return _registry_arm(beside, tip, joints, task, length, fixed, cached=False)
    task_space = resolve_task(
        DEFAULT_TASK if task is None else task, DEFAULT_LENGTH if length is None else length
    )
    search = PackageSearch.of(packages, package_dirs)
    source = read_description(key, format=format, xacro_args=xacro_args, packages=search)
    kin = build_arm_model(
        source.full,
        name=source.name,
        tip=tip,
        joints=joints,
        fixed=fixed,
        mimic=source.mimic,
        length=task_space.length,
        label=source.path.name,
        urdf=source.path,
        package_dirs=(source.path.parent,),
        xml=source.xml,
        format=source.format,
        packages=source.packages,
        notes=source.notes,
    )
    defaults = ArmDefaults(
        poses=named_poses({}, kin.lower, kin.upper, kin.name),
        description=f"{source.format.upper()} {source.path.name}",
        task=task_space.name,
        length=task_space.length,
    )
    return Arm(kin, task_space, defaults)


def _looks_like_path(value: str) -> bool:
    suffixes = (".urdf", ".xml", ".xacro", ".toml")
    return value.endswith(suffixes) or os.sep in value or Path(value).exists()


def _registry_arm(
    spec: RobotSpec,
    tip: str | None,
    joints: Sequence[str] | None,
    task: str | None,
    length: float | None,
    fixed: Mapping[str, float] | None,
    *,
    cached: bool = True,
) -> Arm:
    task_space = resolve_task(
        spec.task if task is None else task, spec.length if length is None else length
    )
    chain = tuple(joints) if joints is not None else spec.joints
    held = tuple(sorted({**spec.fixed, **(fixed or {})}.items()))
    tip_name = spec.tip if tip is None else tip
    if cached:
        kin = _cached_model(spec.name, tip_name, chain, held)
    else:  # an entry outside the registry (its name is not unique)
        kin = _spec_model(spec, tip_name, chain, held)
    resolve_task(spec.task, spec.length)  # fail early on a bad registry default
    defaults = ArmDefaults(
        poses=named_poses(
            spec.poses if chain == spec.joints else {}, kin.lower, kin.upper, spec.name
        ),
        description=spec.description,
        task=spec.task,
        length=spec.length,
    )
    return Arm(kin, task_space, defaults)


_MODELS: dict[tuple[Any, ...], ArmModel] = {}


def _cached_model(
    name: str, tip: str, joints: tuple[str, ...], locked: tuple[tuple[str, float], ...]
) -> ArmModel:
    key = (name, tip, joints, locked)
    if key not in _MODELS:
        _MODELS[key] = _spec_model(get_spec(name), tip, joints, locked)
    # The arrays and mappings are read-only; Pinocchio's models are not, so each caller gets
    # its own copy of them and nothing it does reaches the next load_arm.
    cached = _MODELS[key]
    return dataclasses.replace(
        cached, model=cached.model.copy(), full_model=cached.full_model.copy()
    )


def _spec_model(
    spec: RobotSpec, tip: str, joints: tuple[str, ...], locked: tuple[tuple[str, float], ...]
) -> ArmModel:
    source = read_description(spec.urdf, format="urdf")
    return build_arm_model(
        source.full,
        name=spec.name,
        tip=tip,
        joints=joints,
        fixed=dict(locked),
        mimic=source.mimic,
        length=spec.length,
        label=spec.urdf.name,
        urdf=spec.urdf,
        package_dirs=spec.package_dirs,
        xml=source.xml,
        format="urdf",
        entry=spec,
    )
