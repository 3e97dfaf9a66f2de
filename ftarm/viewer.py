"""Seeing a failure: the arm in a meshcat scene, its locked link, and the dexterity left.

The maths lives elsewhere (:func:`ftarm.fault_tolerance`, :class:`ftarm.arm.Arm`); this module
draws it. Every drawing function takes a :class:`meshcat.Visualizer` as its first argument and
replaces what that visualiser showed:

* :func:`show_locked_joint`: the arm at a pose, drawn from its URDF meshes with Pinocchio's
  ``MeshcatVisualizer``, the locked joint's link in :data:`LOCKED_LINK_RGBA` (magenta); at the
  tip the healthy position ellipsoid and the one left after the failure, an arrow along the
  worst-case direction, and a legend with the numbers.
* :func:`animate_all_failures`: the same for every joint in turn.
* :func:`animate_circle`: the arm with the joint frozen follows a small circle at the tip with
  the remaining joints (resolved-rate motion with the pseudo-inverse of ``fJ``), beside a faint
  copy of the healthy arm doing the same (:func:`track_circle` computes the motion).

Two visualisers are provided: :func:`offline_visualizer` records the scene in memory (no server,
no socket) for :func:`export_html`, which writes one self-contained page; :func:`start_server`
runs meshcat's server bound to the loopback address only, for a live view.

The position ellipsoids use the first three rows of the tip's spatial Jacobian (tip velocity
[m/s] per unit joint velocity [rad/s or m/s]): for joint speeds of norm 1 the tip velocity
fills an ellipsoid with semi-axes ``sigma_i`` [m/s] along the left singular vectors ``u_i``.
They are drawn at one scale ``s`` [m per m/s], the same for both ellipsoids.
"""

from __future__ import annotations

import atexit
import base64
import contextlib
import html
import io
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import umsgpack
from numpy.typing import ArrayLike, NDArray

from ftarm.arm import Arm, ArmModel
from ftarm.exceptions import FtarmError, InvalidInputError, JointNotFoundError, suggest
from ftarm.files import atomic_write
from ftarm.measures import fault_tolerance
from ftarm.tasks import ROW_NAMES

with warnings.catch_warnings():
    # meshcat 0.3.2 imports pyzmq's deprecated zmq.eventloop.ioloop; nothing to act on here.
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation

#: The only address the live server listens on.
LOOPBACK = "127.0.0.1"

#: Colour (RGBA in [0, 1]) of the locked joint's link: pure magenta, in no arm's own meshes.
LOCKED_LINK_RGBA = (1.0, 0.0, 1.0, 1.0)

#: Colours (0xRRGGBB) of the scene's parts.
LOCKED_LINK_COLOR = 0xFF00FF
HEALTHY_COLOR = 0x2CA02C
LOCKED_COLOR = 0xFF7F0E
ARROW_COLOR = 0x1F3FBF
GHOST_COLOR = 0x5B8FD6
TARGET_COLOR = 0x202020

#: Background colour (RGB in [0, 1]), uniform so that screenshots are easy to check.
BACKGROUND_RGB = (0.97, 0.97, 0.97)

#: Default size of the healthy ellipsoid's largest semi-axis, as a share of the arm's reach.
ELLIPSOID_SHARE = 0.15

#: Name of the arm's node in the scene (Pinocchio's ``MeshcatVisualizer`` root).
ROBOT_NODE = "robot"

#: Frames per second of the animations.
FPS = 30.0

#: Singular values of ``fJ`` below this share of its largest are ignored by the pseudo-inverse.
PINV_RCOND = 1e-3

_LEGEND_NODE = "ftarm/legend"
_LEGEND_PROPERTY = "ftarm_legend"
_FOREVER = 1e9  # [s] end time of a legend entry that lasts the whole animation
_REPEAT = 10_000  # animations loop this many times


class ViewerError(FtarmError):
    """The meshcat server cannot be started or the browser cannot render a page."""

    exit_status = 1


# -- results -------------------------------------------------------------------------------


@dataclass(frozen=True)
class SceneInfo:
    """What a scene shows about one locked joint at one pose.

    Attributes:
        robot: The arm's name.
        label: How the pose was chosen (``"pose 'ready'"``, ``"given q"``, ...).
        task: Task-space name.
        task_rows: Names of the task's rows.
        length: Characteristic length ``L`` [m] of the task.
        joint: Name of the locked joint.
        index: Its index in the arm's joints (0-based).
        joint_names: The arm's joints, root to tip.
        q: The configuration [rad or m].
        tip: Tip position in the world frame [m].
        sigma: Singular values of the healthy task Jacobian (unitless), largest first.
        locked_sigma_min: ``f_sigma_m`` of each joint's failure (unitless), ``(n,)``.
        worst_direction: The task direction that loses most after this failure, ``(m,)``.
        arrow: Unit vector [world frame] of the drawn arrow.
        arrow_from: ``"task"`` when the arrow is the linear part of ``worst_direction``, or
            ``"position ellipsoid"`` when that part is too small and the arrow is the least
            axis of the locked position ellipsoid instead.
        healthy_radii: Semi-axes of the healthy position ellipsoid [m/s], largest first.
        healthy_axes: Its axes (columns, a rotation matrix) in the world frame.
        locked_radii: Semi-axes of the position ellipsoid after the failure [m/s].
        locked_axes: Its axes (columns, a rotation matrix).
        scale: Drawing scale of both ellipsoids [m drawn per m/s].
        prismatic: Whether the locked joint is prismatic (its value is in m, not rad).
        highlighted: Names of the visual geometry objects drawn in the highlight colour.
    """

    robot: str
    label: str
    task: str
    task_rows: tuple[str, ...]
    length: float
    joint: str
    index: int
    joint_names: tuple[str, ...]
    q: NDArray[np.float64] = field(repr=False)
    tip: NDArray[np.float64] = field(repr=False)
    sigma: NDArray[np.float64] = field(repr=False)
    locked_sigma_min: NDArray[np.float64] = field(repr=False)
    worst_direction: NDArray[np.float64] = field(repr=False)
    arrow: NDArray[np.float64] = field(repr=False)
    arrow_from: str
    healthy_radii: NDArray[np.float64] = field(repr=False)
    healthy_axes: NDArray[np.float64] = field(repr=False)
    locked_radii: NDArray[np.float64] = field(repr=False)
    locked_axes: NDArray[np.float64] = field(repr=False)
    scale: float
    prismatic: bool = False
    highlighted: tuple[str, ...] = ()

    @property
    def locked(self) -> float:
        """``f_sigma_m``: the dexterity left after this joint's failure (unitless)."""
        return float(self.locked_sigma_min[self.index])

    @property
    def healthy_sigma_min(self) -> float:
        """``sigma_m`` of the healthy arm (unitless)."""
        return float(self.sigma[-1])

    @property
    def share(self) -> float:
        """Share of the healthy ``sigma_m`` left after the failure, in [0, 1]."""
        sm = self.healthy_sigma_min
        return self.locked / sm if sm > 0 else 0.0

    @property
    def worst_case(self) -> float:
        """The pose's worst case: the smallest ``f_sigma_m`` over all joints (unitless)."""
        return float(self.locked_sigma_min.min())

    @property
    def critical_joint(self) -> str:
        """The joint whose failure leaves least."""
        return self.joint_names[int(np.argmin(self.locked_sigma_min))]

    @property
    def direction_text(self) -> str:
        """The worst direction's main components, e.g. ``"+0.81 z +0.48 x +0.35 wy"``."""
        return _direction_text(self.worst_direction, self.task_rows)

    def legend(self) -> list[tuple[str, int | None]]:
        """The legend: ``(text, swatch colour or None)`` per line."""
        arrow = (
            "the arrow is its x, y, z part"
            if self.arrow_from == "task"
            else "mostly rotation, so the arrow is the least axis of the orange ellipsoid"
        )
        return [
            (
                f"{self.robot} at {self.label}: task {self.task} (m = {len(self.task_rows)}), "
                f"L = {self.length:g} m",
                None,
            ),
            (
                f"locked: {self.joint} (joint {self.index + 1} of {len(self.joint_names)})",
                LOCKED_LINK_COLOR,
            ),
            (
                f"dexterity left f_sigma_m = {self.locked:.4f}, {100 * self.share:.1f} % of the "
                f"healthy sigma_m = {self.healthy_sigma_min:.4f} (unitless)",
                None,
            ),
            (
                f"worst case of the pose: {self.worst_case:.4f} (critical joint "
                f"{self.critical_joint})",
                None,
            ),
            (f"worst-case direction {self.direction_text}; {arrow}", ARROW_COLOR),
            (
                "healthy tip-velocity ellipsoid (joint speeds of norm 1), position part",
                HEALTHY_COLOR,
            ),
            (
                f"left after the failure; both drawn at 1 m/s = {self.scale:.3g} m",
                LOCKED_COLOR,
            ),
        ]

    def legend_text(self) -> list[str]:
        """The legend as plain lines (for a terminal)."""
        return [text for text, _ in self.legend()]


@dataclass(frozen=True)
class CircleTrack:
    """A resolved-rate motion of the tip around a circle.

    Attributes:
        joint: Index of the frozen joint, or ``None`` for the healthy arm.
        q: Configurations at each frame [rad or m], ``(frames + 1, n)``.
        target: Target tip positions [m], ``(frames + 1, 3)``.
        tip: Reached tip positions [m], ``(frames + 1, 3)``.
        position_error: Distance from the target [m], ``(frames + 1,)``.
        orientation_error: Angle from the start orientation [rad] (0 when the task has no
            angular row), ``(frames + 1,)``.
    """

    joint: int | None
    q: NDArray[np.float64] = field(repr=False)
    target: NDArray[np.float64] = field(repr=False)
    tip: NDArray[np.float64] = field(repr=False)
    position_error: NDArray[np.float64] = field(repr=False)
    orientation_error: NDArray[np.float64] = field(repr=False)

    @property
    def max_position_error(self) -> float:
        """Largest distance from the target over the motion [m]."""
        return float(self.position_error.max())

    @property
    def max_orientation_error(self) -> float:
        """Largest orientation error over the motion [rad]."""
        return float(self.orientation_error.max())


@dataclass(frozen=True)
class CircleInfo:
    """What :func:`animate_circle` shows.

    Attributes:
        scene: The failure at the start pose.
        radius: Radius of the circle [m].
        period: Duration of one turn [s].
        axes: Unit vectors ``(e1, e2)`` spanning the circle's plane; the tip starts moving
            along ``e2``, the worst-case direction.
        locked: The motion with the joint frozen.
        healthy: The same motion with every joint.
    """

    scene: SceneInfo
    radius: float
    period: float
    axes: NDArray[np.float64] = field(repr=False)
    locked: CircleTrack
    healthy: CircleTrack

    def legend(self) -> list[tuple[str, int | None]]:
        """The legend: ``(text, swatch colour or None)`` per line."""
        s = self.scene
        angular = any(r.startswith("w") for r in s.task_rows)

        def errors(track: CircleTrack) -> str:
            text = f"max tracking error {1000 * track.max_position_error:.2f} mm"
            if angular:
                text += f", {math.degrees(track.max_orientation_error):.2f} deg orientation"
            return text

        head = s.legend()[0]
        return [
            head,
            (
                f"frozen: {s.joint} at {s.q[s.index]:.4f} "
                f"{'m' if s.prismatic else 'rad'}; the other joints follow a "
                f"{1000 * self.radius:g} mm circle in {self.period:g} s (pinv of fJ)",
                LOCKED_LINK_COLOR,
            ),
            (f"arm with the frozen joint: {errors(self.locked)}", LOCKED_COLOR),
            (f"healthy arm (faint): {errors(self.healthy)}", GHOST_COLOR),
            ("target circle; it starts along the worst-case direction", TARGET_COLOR),
        ]

    def legend_text(self) -> list[str]:
        """The legend as plain lines."""
        return [text for text, _ in self.legend()]


# -- arm helpers ---------------------------------------------------------------------------


def joint_index(arm: Arm, joint: str | int) -> int:
    """Index (0-based) of an arm joint given by name or by 1-based number.

    Raises:
        JointNotFoundError: for a name that is not an arm joint, listing the arm's joints.
    """
    if isinstance(joint, (int, np.integer)) and not isinstance(joint, bool):
        if 1 <= joint <= arm.n:
            return int(joint) - 1
        raise JointNotFoundError(
            f"{arm.name} has joints 1 to {arm.n}, not {joint}: {', '.join(arm.joint_names)}"
        )
    name = str(joint)
    if name in arm.joint_names:
        return arm.joint_names.index(name)
    if name.isdigit():
        return joint_index(arm, int(name))
    raise JointNotFoundError(
        f"{name!r} is not a joint of {arm.name}; "
        f"{suggest(name, arm.joint_names, limit=len(arm.joint_names))}"
    )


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


def position_ellipsoid(
    jacobian: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Semi-axes and axes of the tip-velocity ellipsoid of a ``3 x k`` position Jacobian.

    Args:
        jacobian: Linear rows of a spatial Jacobian [m/s per unit joint speed], ``(3, k)``.

    Returns:
        ``(radii (3,), axes (3, 3))``: the singular values [m/s], largest first, zero-padded
        when ``k < 3``, and the left singular vectors as the columns of a rotation matrix.
    """
    J = np.asarray(jacobian, dtype=float)
    if J.shape[1] == 0:
        return np.zeros(3), np.eye(3)
    U, s, _ = np.linalg.svd(J, full_matrices=True)
    radii = np.zeros(3)
    radii[: s.size] = s
    if np.linalg.det(U) < 0:
        U[:, -1] = -U[:, -1]
    return radii, U


def failure_summary(
    arm: Arm,
    q: ArrayLike,
    joint: str | int,
    *,
    scale: float | None = None,
    label: str | None = None,
) -> SceneInfo:
    """The numbers a scene shows for one locked joint (no drawing).

    Args:
        arm: The arm and its task space.
        q: Configuration [rad or m].
        joint: The locked joint (name or 1-based number).
        scale: Ellipsoid drawing scale [m per m/s]; default: the healthy ellipsoid's largest
            semi-axis is :data:`ELLIPSOID_SHARE` of the arm's :func:`reach`.
        label: How the pose was chosen, for the legend.

    Returns:
        The :class:`SceneInfo` (``highlighted`` empty).

    Raises:
        JointNotFoundError: for an unknown joint.
        InvalidInputError: for a bad ``q`` or ``scale``.
    """
    qv = arm.check_q(q, within_limits=False)
    f = joint_index(arm, joint)
    J = arm.jacobian(qv)
    ft = fault_tolerance(J)
    J6 = arm.spatial_jacobian(qv)
    healthy_radii, healthy_axes = position_ellipsoid(J6[:3])
    locked_radii, locked_axes = position_ellipsoid(np.delete(J6[:3], f, axis=1))
    if scale is None:
        top = float(healthy_radii[0])
        scale = ELLIPSOID_SHARE * reach(arm, qv) / top if top > 0 else 1.0
    elif not (math.isfinite(scale) and scale > 0):
        raise InvalidInputError(f"the ellipsoid scale must be a positive number, got {scale}")
    direction = np.asarray(ft.worst_direction[f], dtype=float)
    linear = np.zeros(3)
    for value, row in zip(direction, arm.task.row_names, strict=True):
        if row in ROW_NAMES[:3]:
            linear[ROW_NAMES.index(row)] = value
    if np.linalg.norm(linear) >= 0.3:
        arrow, source = linear / np.linalg.norm(linear), "task"
    else:
        arrow, source = locked_axes[:, -1].copy(), "position ellipsoid"
    if label is None:
        label = next(
            (f"pose {k!r}" for k, v in arm.poses.items() if np.allclose(v, qv)), "the given q"
        )
    return SceneInfo(
        robot=arm.name,
        label=label,
        task=arm.task.name,
        task_rows=arm.task.row_names,
        length=arm.length,
        joint=arm.joint_names[f],
        index=f,
        joint_names=arm.joint_names,
        q=qv,
        tip=arm.tip_pose(qv)[1],
        sigma=np.asarray(ft.sigma, dtype=float),
        locked_sigma_min=np.asarray(ft.locked_sigma_min, dtype=float),
        worst_direction=direction,
        arrow=arrow,
        arrow_from=source,
        healthy_radii=healthy_radii,
        healthy_axes=healthy_axes,
        locked_radii=locked_radii,
        locked_axes=locked_axes,
        scale=float(scale),
        prismatic=bool(arm.kin.prismatic[f]),
    )


def _direction_text(u: NDArray[np.float64], rows: Sequence[str]) -> str:
    order = np.argsort(-np.abs(u))
    parts = [f"{u[i]:+.2f} {rows[i]}" for i in order if abs(u[i]) >= 0.15][:3]
    return " ".join(parts) or "-"


# -- resolved-rate motion --------------------------------------------------------------------


def circle_axes(info: SceneInfo) -> NDArray[np.float64]:
    """Unit vectors ``(e1, e2)`` [world frame] of a circle that starts along the arrow.

    ``e2`` is the scene's arrow (the worst-case direction); ``e1`` is the healthy ellipsoid's
    largest axis made orthogonal to it (or any orthogonal direction).
    """
    e2 = info.arrow / np.linalg.norm(info.arrow)
    for candidate in (info.healthy_axes[:, 0], np.array([0.0, 0.0, 1.0]), np.eye(3)[0]):
        e1 = candidate - (candidate @ e2) * e2
        if np.linalg.norm(e1) > 1e-6:
            return np.array([e1 / np.linalg.norm(e1), e2])
    return np.array([np.eye(3)[1], e2])  # pragma: no cover - e2 cannot match all three


def track_circle(
    arm: Arm,
    q: ArrayLike,
    joint: int | None,
    *,
    radius: float,
    axes: ArrayLike,
    frames: int,
    period: float,
    substeps: int = 8,
    gain: float = 5.0,
) -> CircleTrack:
    """Resolved-rate motion of the tip around a circle, with one joint frozen or none.

    The target starts at the tip's position at ``q`` and runs once around the circle
    ``c - r cos(t) e1 + r sin(t) e2`` (``c = p0 + r e1``); the orientation target is the start
    orientation. Each step moves the joints by ``pinv(fJ) (x_dot + gain * error)`` in the
    arm's task space (``fJ`` = the task Jacobian without the frozen joint's column; singular
    values below :data:`PINV_RCOND` of the largest are ignored), then clips them to their
    limits.

    Args:
        arm: The arm and its task space.
        q: Start configuration [rad or m].
        joint: Index of the frozen joint, or ``None`` for the healthy arm.
        radius: Circle radius [m].
        axes: ``(e1, e2)``, orthonormal [world frame].
        frames: Number of recorded frames (steps of ``period / frames`` seconds).
        period: Duration of the turn [s].
        substeps: Integration steps per frame.
        gain: Feedback gain on the task error [1/s].

    Returns:
        The :class:`CircleTrack`.
    """
    if frames < 2 or substeps < 1:
        raise InvalidInputError(f"a circle needs at least 2 frames, got {frames}")
    if not (math.isfinite(radius) and radius > 0):
        raise InvalidInputError(f"the circle radius must be a positive number of metres: {radius}")
    qk = arm.check_q(q, within_limits=False).copy()
    e1, e2 = np.asarray(axes, dtype=float)
    R0, p0 = arm.tip_pose(qk)
    centre = p0 + radius * e1
    omega = 2 * math.pi / period
    rows = list(arm.task.rows)
    row_scale = arm.task.row_scale
    unit = np.where(arm.kin.prismatic, arm.length, 1.0)
    limited = ~arm.kin.continuous
    lower, upper = arm.kin.lower, arm.kin.upper
    dt = period / (frames * substeps)

    def target(t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        a = omega * t
        p = centre - radius * math.cos(a) * e1 + radius * math.sin(a) * e2
        v = radius * omega * (math.sin(a) * e1 + math.cos(a) * e2)
        return p, v

    Q = np.empty((frames + 1, arm.n))
    targets = np.empty((frames + 1, 3))
    tips = np.empty((frames + 1, 3))
    pos_err = np.empty(frames + 1)
    rot_err = np.empty(frames + 1)
    angular = any(i >= 3 for i in rows)

    def record(k: int) -> None:
        R, p = arm.tip_pose(qk)
        Q[k], targets[k], tips[k] = qk, target(k * period / frames)[0], p
        pos_err[k] = np.linalg.norm(p - targets[k])
        rot_err[k] = np.linalg.norm(pin.log3(R0 @ R.T)) if angular else 0.0

    record(0)
    for k in range(frames):
        for s in range(substeps):
            t = (k * substeps + s) * dt
            pd, vd = target(t)
            R, p = arm.tip_pose(qk)
            twist = np.concatenate([vd + gain * (pd - p), gain * pin.log3(R0 @ R.T)])
            xdot = twist[rows] * row_scale
            J = arm.jacobian(qk)
            if joint is None:
                dq = np.linalg.pinv(J, rcond=PINV_RCOND) @ xdot
            else:
                dq = np.insert(
                    np.linalg.pinv(np.delete(J, joint, axis=1), rcond=PINV_RCOND) @ xdot,
                    joint,
                    0.0,
                )
            qk = qk + dt * unit * dq
            qk[limited] = np.clip(qk[limited], lower[limited], upper[limited])
        record(k + 1)
    return CircleTrack(
        joint=joint,
        q=Q,
        target=targets,
        tip=tips,
        position_error=pos_err,
        orientation_error=rot_err,
    )


# -- visualisers ---------------------------------------------------------------------------


class SceneRecorder:
    """A stand-in for meshcat's server window that keeps the scene in memory.

    It stores every command the way meshcat's server does (one object, its properties, one
    transform and one animation per path) and produces the same static HTML page, without a
    server, a socket or a browser. Use it through :func:`offline_visualizer`.
    """

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.web_url = ""
        self.server_proc = None

    def send(self, command: Any) -> None:
        """Record one meshcat command (``SetObject``, ``SetTransform``, ...)."""
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in data.get("path", "").split("/") if p]
        if kind == "set_object":
            node = find_node(self.tree, path)
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(packed)
        elif kind == "set_animation":
            find_node(self.tree, path).animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:
            raise InvalidInputError(f"the offline recorder cannot handle {kind!r} commands")

    def commands(self) -> list[dict[str, Any]]:
        """The recorded commands, decoded, in the order the page replays them."""
        return [umsgpack.unpackb(packed) for packed in self._packed()]

    def _packed(self) -> list[bytes]:
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def get_scene(self) -> str:
        """The static HTML page, in the format of meshcat's server."""
        script = Path(meshcat.__file__).parent.joinpath("viewer", "dist", "main.min.js")
        commands = "".join(
            _FETCH_COMMAND.format(base64.b64encode(packed).decode("ascii"))
            for packed in self._packed()
        )
        return _STATIC_PAGE.format(mainminjs=script.read_text(encoding="utf-8"), commands=commands)

    def close(self) -> None:
        """Nothing to close."""


# The page and the command format of meshcat's server (meshcat/servers/zmqserver.py, 0.3.2).
_FETCH_COMMAND = """
fetch("data:application/octet-binary;base64,{}")
    .then(res => res.arrayBuffer())
    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));
    """

_STATIC_PAGE = """
<!DOCTYPE html>
<html>
    <head> <meta charset=utf-8> <title>MeshCat</title> </head>
    <body>
        <div id="meshcat-pane">
        </div>
        <script>
            {mainminjs}
        </script>
        <script>
            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
            {commands}
        </script>
         <style>
            body {{margin: 0; }}
            #meshcat-pane {{
                width: 100vw;
                height: 100vh;
                overflow: hidden;
            }}
        </style>
        <script id="embedded-json"></script>
    </body>
</html>
"""


def offline_visualizer() -> Any:
    """A :class:`meshcat.Visualizer` that records the scene in memory, for :func:`export_html`.

    No server is started and no socket is opened.
    """
    return meshcat.Visualizer(window=SceneRecorder())


_SERVER_CODE = f"""
from meshcat.servers.zmqserver import ZMQWebSocketBridge

class LoopbackBridge(ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **kw: listen(port, address={LOOPBACK!r}, **kw)
        return app

bridge = LoopbackBridge(host={LOOPBACK!r})
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""


def start_server(*, timeout: float = 30.0) -> Any:
    """Start meshcat's server bound to :data:`LOOPBACK` only and connect a visualiser to it.

    meshcat 0.3.2's own server binds its web port on every interface; this one passes the
    loopback address to both the ZeroMQ and the web socket, so nothing outside this machine
    can connect. Stop it with :func:`stop_server`.

    Args:
        timeout: Seconds to wait for the server to report its addresses.

    Returns:
        A :class:`meshcat.Visualizer`; ``viz.url()`` is the page to open, and
        ``viz.window.server_proc`` the server process.

    Raises:
        ViewerError: if the server does not start.
    """
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", _SERVER_CODE],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    urls: dict[str, str] = {}

    def read() -> None:
        assert proc.stdout is not None
        for raw in proc.stdout:
            line = raw.decode("utf-8", "replace").strip()
            key, _, value = line.partition("=")
            if key in ("zmq_url", "web_url") and key not in urls:
                urls[key] = value
        # keep draining until the process ends, so that it never blocks on a full pipe

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    waited = 0.0
    while len(urls) < 2 and proc.poll() is None and waited < timeout:
        reader.join(0.05)
        waited += 0.05
    if len(urls) < 2:
        _terminate(proc)
        raise ViewerError("the meshcat server did not start; is meshcat installed with tornado?")
    with contextlib.redirect_stdout(io.StringIO()):
        viz = meshcat.Visualizer(zmq_url=urls["zmq_url"])
    viz.window.server_proc = proc
    atexit.register(_terminate, proc)
    return viz


def stop_server(viz: Any) -> None:
    """Stop the server that :func:`start_server` started for ``viz`` (no-op otherwise)."""
    window = viz.window
    socket = getattr(window, "zmq_socket", None)
    if socket is not None:
        socket.close(linger=0)
    proc = getattr(window, "server_proc", None)
    if proc is not None:
        _terminate(proc)
        window.server_proc = None


def _terminate(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


# -- the stage: an arm loaded into a visualiser ---------------------------------------------

_GEOMETRY: dict[tuple[str, tuple[str, ...]], Any] = {}
_SOLIDS: dict[tuple[str, str], tuple[Any, bool]] = {}


def _visual_geometry(kin: ArmModel) -> Any:
    key = (str(kin.urdf), tuple(str(p) for p in kin.package_dirs))
    if key not in _GEOMETRY:
        _GEOMETRY[key] = pin.buildGeomFromUrdf(
            kin.full_model, str(kin.urdf), pin.GeometryType.VISUAL, package_dirs=list(key[1])
        )
    return _GEOMETRY[key]


def _solid_geometry(urdf: str, gobj: Any) -> tuple[Any, bool] | None:
    """A single-colour meshcat geometry of a geometry object, and whether meshScale applies.

    Meshes come from the collision-library copy Pinocchio loaded (binary vertices, already
    scaled), which is much smaller than the mesh file's text; primitives from Pinocchio.
    """
    from pinocchio.visualize import meshcat_visualizer as pmv

    key = (urdf, gobj.name)
    if key not in _SOLIDS:
        geom = gobj.geometry
        name = type(geom).__name__
        if hasattr(geom, "num_tris") and hasattr(geom, "vertices"):
            vertices = np.asarray(geom.vertices(), dtype=np.float32)
            faces = np.array(
                [[t[0], t[1], t[2]] for t in (geom.tri_indices(i) for i in range(geom.num_tris))],
                dtype=np.uint32,
            ).reshape(-1, 3)
            if faces.size == 0:
                return None
            _SOLIDS[key] = ((vertices, faces), False)
        elif name in ("Box", "Cylinder", "Sphere", "Capsule", "Cone"):
            _SOLIDS[key] = (None, True)
        else:
            return None
    payload, scaled = _SOLIDS[key]
    if payload is None:
        prim = pmv.loadPrimitive(gobj)
        return (prim, True) if prim is not None else None
    vertices, faces = payload
    return mg.TriangularMeshGeometry(vertices, faces), scaled


class _Stage:
    """The arm loaded into a visualiser: Pinocchio's meshcat visualiser and the placements."""

    def __init__(self, viz: Any, arm: Arm) -> None:
        from pinocchio.visualize import MeshcatVisualizer

        self.viz = viz
        self.arm = arm
        self.model = arm.kin.full_model
        self.geom = _visual_geometry(arm.kin)
        self.urdf = str(arm.kin.urdf)
        self.data = self.model.createData()
        self.geom_data = pin.GeometryData(self.geom)
        self.pin_viz = MeshcatVisualizer(self.model, None, self.geom)
        self.pin_viz.initViewer(viewer=viz)
        self.pin_viz.loadViewerModel(rootNodeName=ROBOT_NODE)
        self.objects = list(self.geom.geometryObjects)
        self.nodes = [
            self.pin_viz.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in self.objects
        ]

    def display(self, q: NDArray[np.float64]) -> None:
        self.pin_viz.display(full_configuration(self.arm, q))

    def placements(self, q: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        """Rigid world placement (4 x 4) of each geometry object at arm configuration q."""
        pin.forwardKinematics(self.model, self.data, full_configuration(self.arm, q))
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.geom_data)
        return [np.array(self.geom_data.oMg[i].homogeneous) for i in range(len(self.objects))]

    def link_objects(self, f: int) -> list[int]:
        """Geometry objects of the link that joint f moves (or the first link below with any)."""
        model = self.model
        frontier = [model.getJointId(self.arm.joint_names[f])]
        while frontier:
            found = [i for i, g in enumerate(self.objects) if g.parentJoint in frontier]
            if found:
                return found
            frontier = [j for j in range(1, model.njoints) if model.parents[j] in frontier]
        return []

    def arm_points(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Corner points [m] of the boxes around the arm's geometry (for the camera)."""
        model = self.model
        arm_ids = {model.getJointId(n) for n in self.arm.joint_names}
        first = min(arm_ids)
        keep = set(arm_ids) | {model.parents[first]}
        for j in range(1, model.njoints):  # everything below an arm joint
            k = j
            while k > 0 and k not in arm_ids:
                k = model.parents[k]
            if k > 0:
                keep.add(j)
        points = []
        for T, gobj in zip(self.placements(q), self.objects, strict=True):
            if gobj.parentJoint not in keep:
                continue
            local = _local_corners(gobj)
            points.append(local @ T[:3, :3].T + T[:3, 3])
        if not points:
            return np.zeros((1, 3))
        return np.vstack(points)

    def solid(self, path: str, index: int, color: int, opacity: float) -> bool:
        """Draw geometry object ``index`` in one colour at ``path``; False if unsupported."""
        result = _solid_geometry(self.urdf, self.objects[index])
        if result is None:
            return False
        geometry, _ = result
        props: dict[str, Any] = {}
        if opacity < 1:
            # pushed back in depth, so that it never flickers where it overlaps an opaque mesh
            props.update(
                depthWrite=False, polygonOffset=True, polygonOffsetFactor=2, polygonOffsetUnits=2
            )
        material = mg.MeshLambertMaterial(color=color, opacity=opacity, **props)
        self.viz[path].set_object(geometry, material)
        return True

    def solid_transform(self, index: int, T: NDArray[np.float64]) -> NDArray[np.float64]:
        """The node transform of a solid copy of object ``index`` placed at rigid ``T``."""
        result = _SOLIDS.get((self.urdf, self.objects[index].name))
        if result is not None and result[1]:
            scale = np.asarray(self.objects[index].meshScale, dtype=float)
            return T @ np.diag([*scale, 1.0])
        return T

    def pin_transform(self, index: int, T: NDArray[np.float64]) -> NDArray[np.float64]:
        """The transform Pinocchio gives its own node for object ``index`` at rigid ``T``."""
        scale = np.asarray(self.objects[index].meshScale, dtype=float)
        return T @ np.diag([*scale, 1.0])


def _local_corners(gobj: Any) -> NDArray[np.float64]:
    geom = gobj.geometry
    name = type(geom).__name__
    scale = np.abs(np.asarray(gobj.meshScale, dtype=float))
    if hasattr(geom, "vertices") and hasattr(geom, "num_vertices") and geom.num_vertices:
        v = np.asarray(geom.vertices(), dtype=float)
        lo, hi = v.min(axis=0), v.max(axis=0)
    elif name == "Box":
        hi = np.asarray(geom.halfSide, dtype=float) * scale
        lo = -hi
    elif name in ("Cylinder", "Capsule", "Cone"):
        hi = np.array([geom.radius, geom.radius, geom.halfLength]) * scale
        lo = -hi
    elif name == "Sphere":
        hi = np.full(3, geom.radius) * scale
        lo = -hi
    else:
        lo = hi = np.zeros(3)
    return np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )


def _reset(viz: Any) -> None:
    viz.delete()
    window = viz.window
    if isinstance(window, SceneRecorder):
        window.tree.animation = None
    viz["/Background"].set_property("top_color", list(BACKGROUND_RGB))
    viz["/Background"].set_property("bottom_color", list(BACKGROUND_RGB))
    viz["/Grid"].set_property("visible", False)
    viz["/Axes"].set_property("visible", False)


def _rotation_to(direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """A rotation whose y axis (three.js's cylinder axis) is ``direction``."""
    y = direction / np.linalg.norm(direction)
    helper = np.eye(3)[int(np.argmin(np.abs(y)))]
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    return np.column_stack([x, y, z])


def _homogeneous(R: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def _draw_ellipsoid(
    viz: Any,
    path: str,
    radii: NDArray[np.float64],
    axes: NDArray[np.float64],
    centre: NDArray[np.float64],
    scale: float,
    color: int,
    opacity: float,
) -> None:
    drawn = np.asarray(radii, dtype=float) * scale
    floor = max(1e-4, 0.02 * float(drawn.max(initial=0.0)))
    drawn = np.maximum(drawn, floor)
    material = mg.MeshLambertMaterial(color=color, opacity=opacity, depthWrite=False)
    viz[path].set_object(mg.Ellipsoid(drawn), material)
    viz[path].set_transform(_homogeneous(axes, centre))


def _draw_arrow(
    viz: Any,
    path: str,
    origin: NDArray[np.float64],
    direction: NDArray[np.float64],
    length: float,
    color: int,
) -> None:
    """A double-headed arrow [m] through ``origin`` along the axis ``direction``.

    A direction that loses dexterity loses it both ways, so both heads are drawn (and at
    least one is in sight whichever way the camera looks).
    """
    head = 0.22 * length
    shaft = length - head
    radius = 0.03 * length
    material = mg.MeshLambertMaterial(color=color)
    flip = np.diag([1.0, -1.0, -1.0])  # half a turn about x: y goes to -y
    viz[path].set_transform(_homogeneous(_rotation_to(direction), origin))
    viz[f"{path}/shaft"].set_object(mg.Cylinder(2 * shaft, radius), material)
    cone = mg.Cylinder(head, radiusTop=0.0, radiusBottom=2.4 * radius)
    for name, R, sign in (("head", np.eye(3), 1.0), ("tail", flip, -1.0)):
        viz[f"{path}/{name}"].set_object(cone, material)
        viz[f"{path}/{name}"].set_transform(
            _homogeneous(R, np.array([0.0, sign * (shaft + head / 2), 0.0]))
        )


def _draw_failure(stage: _Stage, info: SceneInfo, placements: list[NDArray[np.float64]]) -> str:
    """Magenta link copies, locked ellipsoid and arrow of one failure, in one group node."""
    viz = stage.viz
    group = f"ftarm/failure/{info.joint}"
    for i in stage.link_objects(info.index):
        path = f"{group}/link/{stage.objects[i].name}"
        if stage.solid(path, i, LOCKED_LINK_COLOR, 1.0):
            viz[path].set_transform(stage.solid_transform(i, placements[i]))
    _draw_ellipsoid(
        viz,
        f"{group}/ellipsoid",
        info.locked_radii,
        info.locked_axes,
        info.tip,
        info.scale,
        LOCKED_COLOR,
        0.6,
    )
    length = 1.35 * float(info.healthy_radii[0]) * info.scale
    _draw_arrow(viz, f"{group}/arrow", info.tip, info.arrow, length, ARROW_COLOR)
    return group


def _highlighted(stage: _Stage, f: int) -> tuple[str, ...]:
    return tuple(
        stage.objects[i].name
        for i in stage.link_objects(f)
        if _solid_geometry(stage.urdf, stage.objects[i]) is not None
    )


def _frame_camera(viz: Any, points: NDArray[np.float64]) -> None:
    """Aim the camera at ``points`` [m] from a three-quarter view that fits them.

    The view looks at the points' best-fit plane from its normal, raised and turned a little;
    the distance fits them (in perspective) in a 4:3 window, leaving its bottom quarter free
    for the legend.
    """
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    _, _, vt = np.linalg.svd(points - points.mean(axis=0), full_matrices=True)
    normal = vt[-1]
    if normal @ np.array([0.3, -1.0, 0.5]) < 0:
        normal = -normal
    up = np.array([0.0, 0.0, 1.0])
    side = np.cross(up, normal)
    side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-6 else np.eye(3)[0]
    view = normal + 0.45 * up + 0.35 * side
    view /= np.linalg.norm(view)
    right = np.cross(-view, up)
    right = right / np.linalg.norm(right) if np.linalg.norm(right) > 1e-6 else np.eye(3)[0]
    cam_up = np.cross(right, -view)
    rel = points - centre
    x, y, z = rel @ right, rel @ cam_up, rel @ view
    tan_v = math.tan(math.radians(75.0) / 2)
    tan_h = tan_v * 4 / 3
    top, bottom, half_width = 0.9, 0.45, 0.9  # shares of the half field of view
    dx = 0.5 * float(x.max() + x.min())
    best: tuple[float, float] | None = None
    for dy in np.linspace(float(y.min()), float(y.max()), 41):
        above = np.maximum(y - dy, 0.0) / (top * tan_v)
        below = np.maximum(dy - y, 0.0) / (bottom * tan_v)
        sideways = np.abs(x - dx) / (half_width * tan_h)
        distance = float(np.max(z + np.maximum(np.maximum(above, below), sideways)))
        if best is None or distance < best[0]:
            best = (distance, float(dy))
    assert best is not None
    distance, dy = best
    distance = max(distance, 1e-2)
    target = centre + dx * right + dy * cam_up
    offset = distance * view
    # meshcat 0.3.2's orbit controls always look at the world origin, so the scene moves
    # instead of the camera's target: the target goes to the origin.
    viz.set_transform(_homogeneous(np.eye(3), -target))
    viz["/Cameras/default"].set_transform(np.eye(4))
    # The camera sits in a frame turned +90 deg about x (three.js is y-up): (x, y, z) world
    # offsets are (x, z, -y) there.
    viz["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )


def _legend_html(lines: Iterable[tuple[str, int | None]]) -> str:
    out = []
    for k, (text, color) in enumerate(lines):
        swatch = (
            f'<span class="sw" style="background:#{color:06x}"></span>' if color is not None else ""
        )
        tag = "b" if k == 0 else "span"
        out.append(f"<div>{swatch}<{tag}>{html.escape(text)}</{tag}></div>")
    return "".join(out)


def _set_legend(viz: Any, entries: list[tuple[float, float, list[tuple[str, int | None]]]]) -> None:
    viz[_LEGEND_NODE].set_property(
        _LEGEND_PROPERTY,
        [{"t0": t0, "t1": t1, "html": _legend_html(lines)} for t0, t1, lines in entries],
    )


def _threejs_trs(
    T: NDArray[np.float64],
) -> tuple[list[float], list[float]]:
    """Position and quaternion (x, y, z, w) that three.js's ``Matrix4.decompose`` gives T."""
    A = T[:3, :3]
    s = np.linalg.norm(A, axis=0)
    if np.linalg.det(A) < 0:
        s[0] = -s[0]
    R = A / s
    quat = pin.Quaternion(R)
    quat.normalize()
    return [float(v) for v in T[:3, 3]], [float(v) for v in quat.coeffs()]


def _key_pose(frame: Any, T: NDArray[np.float64]) -> None:
    position, quaternion = _threejs_trs(T)
    frame.set_property("position", "vector3", position)
    frame.set_property("quaternion", "quaternion", quaternion)


def _overlay(color: int) -> Any:
    """A material drawn over everything else (after the opaque objects, no depth test)."""
    return mg.MeshLambertMaterial(color=color, opacity=0.95, depthTest=False, depthWrite=False)


def _tube(
    points: NDArray[np.float64], radius: float, *, closed: bool = True, sides: int = 10
) -> Any:
    """A tube [m] through ``points`` (k, 3), as a triangle mesh."""
    k = len(points)
    tangents = np.roll(points, -1, axis=0) - np.roll(points, 1, axis=0)
    if not closed:
        tangents[0] = points[1] - points[0]
        tangents[-1] = points[-1] - points[-2]
    norms = np.linalg.norm(tangents, axis=1, keepdims=True)
    tangents = np.where(norms > 1e-12, tangents / np.maximum(norms, 1e-12), np.eye(3)[0])
    normal = np.cross(tangents[0], np.eye(3)[int(np.argmin(np.abs(tangents[0])))])
    vertices = []
    for p, t in zip(points, tangents, strict=True):
        n = normal - (normal @ t) * t
        n /= np.linalg.norm(n)
        b = np.cross(t, n)
        for a in np.linspace(0, 2 * math.pi, sides, endpoint=False):
            vertices.append(p + radius * (math.cos(a) * n + math.sin(a) * b))
    faces = []
    for i in range(k if closed else k - 1):
        j = (i + 1) % k
        for s in range(sides):
            t = (s + 1) % sides
            faces.append([i * sides + s, j * sides + s, j * sides + t])
            faces.append([i * sides + s, j * sides + t, i * sides + t])
    return mg.TriangularMeshGeometry(np.array(vertices), np.array(faces))


# -- scenes ----------------------------------------------------------------------------------


def show_locked_joint(
    viz: Any,
    arm: Arm,
    q: ArrayLike,
    joint: str | int,
    *,
    scale: float | None = None,
    label: str | None = None,
) -> SceneInfo:
    """Draw the arm at ``q`` with ``joint`` locked, and what is left of its dexterity.

    The scene: the arm from its URDF meshes, the locked joint's link in magenta
    (:data:`LOCKED_LINK_RGBA`); at the tip the healthy position ellipsoid (green, translucent)
    and the one left after the failure (orange), both at one scale; an arrow (blue) along the
    worst-case direction; and a legend (in pages written by :func:`export_html`).

    Args:
        viz: The meshcat visualiser; its scene is replaced.
        arm: The arm and its task space.
        q: Configuration [rad or m].
        joint: The locked joint (name or 1-based number).
        scale: Ellipsoid drawing scale [m per m/s] (default: see :func:`failure_summary`).
        label: How the pose was chosen, for the legend.

    Returns:
        The :class:`SceneInfo` with the numbers shown.

    Raises:
        JointNotFoundError: for an unknown joint.
    """
    info = failure_summary(arm, q, joint, scale=scale, label=label)
    _reset(viz)
    stage = _Stage(viz, arm)
    stage.display(info.q)
    placements = stage.placements(info.q)
    _draw_ellipsoid(
        viz,
        "ftarm/healthy_ellipsoid",
        info.healthy_radii,
        info.healthy_axes,
        info.tip,
        info.scale,
        HEALTHY_COLOR,
        0.3,
    )
    _draw_failure(stage, info, placements)
    info = replace(info, highlighted=_highlighted(stage, info.index))
    for i in stage.link_objects(info.index):
        if stage.objects[i].name in info.highlighted:
            viz[stage.nodes[i]].set_property("visible", False)
    _frame_camera(viz, _scene_points(stage, info))
    _set_legend(viz, [(0.0, _FOREVER, info.legend())])
    return info


def _scene_points(stage: _Stage, info: SceneInfo) -> NDArray[np.float64]:
    extent = float(info.healthy_radii[0]) * info.scale * 1.35
    tip_box = info.tip + extent * np.array(
        [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float
    )
    return np.vstack([stage.arm_points(info.q), tip_box])


def animate_all_failures(
    viz: Any,
    arm: Arm,
    q: ArrayLike,
    *,
    seconds: float = 2.0,
    scale: float | None = None,
    label: str | None = None,
) -> tuple[SceneInfo, ...]:
    """An animation that steps through the failure of every joint in turn.

    Each joint is shown locked for ``seconds`` as in :func:`show_locked_joint` (its link in
    magenta, its ellipsoid and arrow, its legend); the healthy ellipsoid and the scale stay.

    Args:
        viz: The meshcat visualiser; its scene is replaced.
        arm: The arm and its task space.
        q: Configuration [rad or m].
        seconds: How long each failure is shown [s].
        scale: Ellipsoid drawing scale [m per m/s] (default: see :func:`failure_summary`).
        label: How the pose was chosen, for the legend.

    Returns:
        One :class:`SceneInfo` per joint, root to tip.
    """
    if not (math.isfinite(seconds) and seconds > 0):
        raise InvalidInputError(f"seconds per joint must be positive, got {seconds}")
    first = failure_summary(arm, q, arm.joint_names[0], scale=scale, label=label)
    infos = [first] + [
        failure_summary(arm, first.q, name, scale=first.scale, label=first.label)
        for name in arm.joint_names[1:]
    ]
    _reset(viz)
    stage = _Stage(viz, arm)
    stage.display(first.q)
    placements = stage.placements(first.q)
    _draw_ellipsoid(
        viz,
        "ftarm/healthy_ellipsoid",
        first.healthy_radii,
        first.healthy_axes,
        first.tip,
        first.scale,
        HEALTHY_COLOR,
        0.3,
    )
    groups = []
    for k, info in enumerate(infos):
        groups.append(_draw_failure(stage, info, placements))
        infos[k] = replace(info, highlighted=_highlighted(stage, info.index))
    frames_per = max(1, round(seconds * FPS))
    anim = Animation(default_framerate=FPS)
    n = arm.n
    for f, (group, info) in enumerate(zip(groups, infos, strict=True)):
        originals = [
            stage.nodes[i]
            for i in stage.link_objects(f)
            if stage.objects[i].name in info.highlighted
        ]
        viz[group].set_property("visible", f == 0)
        for node in originals:
            viz[node].set_property("visible", f != 0)
        for k in range(n + 1):
            on = f == min(k, n - 1)
            with anim.at_frame(viz, k * frames_per) as frame:
                frame[group].set_property("visible", "boolean", on)
                for node in originals:
                    frame[node].set_property("visible", "boolean", not on)
    _frame_camera(viz, _scene_points(stage, first))
    period = frames_per / FPS
    _set_legend(
        viz,
        [
            (
                f * period,
                (f + 1) * period if f < n - 1 else _FOREVER,
                [
                    *info.legend(),
                    (f"animation: the failure of each joint in turn, {period:g} s each", None),
                ],
            )
            for f, info in enumerate(infos)
        ],
    )
    viz.set_animation(anim, play=True, repetitions=_REPEAT)
    return tuple(infos)


def animate_circle(
    viz: Any,
    arm: Arm,
    q: ArrayLike,
    joint: str | int,
    *,
    radius: float = 0.03,
    steps: int = 120,
    period: float = 4.0,
    label: str | None = None,
) -> CircleInfo:
    """An animation: the arm with ``joint`` frozen follows a small circle at the tip.

    The other joints move by resolved rate with the pseudo-inverse of ``fJ``
    (:func:`track_circle`); a faint copy of the healthy arm does the same with every joint.
    The circle starts at the tip and leaves along the worst-case direction. The legend gives
    both tracking errors.

    Args:
        viz: The meshcat visualiser; its scene is replaced.
        arm: The arm and its task space.
        q: Start configuration [rad or m].
        joint: The frozen joint (name or 1-based number).
        radius: Circle radius [m].
        steps: Animation frames over one turn.
        period: Duration of the turn [s].
        label: How the pose was chosen, for the legend.

    Returns:
        The :class:`CircleInfo`.
    """
    if steps < 2:
        raise InvalidInputError(f"the circle needs at least 2 steps, got {steps}")
    if not (math.isfinite(period) and period > 0):
        raise InvalidInputError(f"the period must be a positive number of seconds, got {period}")
    info = failure_summary(arm, q, joint, label=label)
    axes = circle_axes(info)
    kwargs: dict[str, Any] = {"radius": radius, "axes": axes, "frames": steps, "period": period}
    locked = track_circle(arm, info.q, info.index, **kwargs)
    healthy = track_circle(arm, info.q, None, **kwargs)
    _reset(viz)
    stage = _Stage(viz, arm)
    stage.display(info.q)
    start = stage.placements(info.q)
    link = [i for i in stage.link_objects(info.index)]
    info = replace(info, highlighted=_highlighted(stage, info.index))
    copies = {}
    for i in link:
        path = f"ftarm/failure/{info.joint}/link/{stage.objects[i].name}"
        if stage.solid(path, i, LOCKED_LINK_COLOR, 1.0):
            viz[path].set_transform(stage.solid_transform(i, start[i]))
            viz[stage.nodes[i]].set_property("visible", False)
            copies[i] = path
    ghosts = {}
    for i in range(len(stage.objects)):
        path = f"ftarm/healthy/{stage.objects[i].name}"
        if stage.solid(path, i, GHOST_COLOR, 0.28):
            viz[path].set_transform(stage.solid_transform(i, start[i]))
            ghosts[i] = path
    ring = np.array(
        [
            info.tip + radius * (1 - math.cos(a)) * axes[0] + radius * math.sin(a) * axes[1]
            for a in np.linspace(0, 2 * math.pi, 96, endpoint=False)
        ]
    )
    size = reach(arm, info.q)
    tube = max(0.06 * radius, 0.002 * size)
    # The circle, the failed arm's tip path and both tips are drawn over the arm (no depth
    # test), so that the hand never hides them.
    viz["ftarm/target"].set_object(_tube(ring, tube), _overlay(TARGET_COLOR))
    moved = np.linalg.norm(np.diff(locked.tip, axis=0), axis=1) > 1e-5
    trace = locked.tip[np.r_[0, np.flatnonzero(moved) + 1]]
    if len(trace) >= 2:
        viz["ftarm/trace_locked"].set_object(
            _tube(trace, 0.8 * tube, closed=False), _overlay(LOCKED_COLOR)
        )
    marker = max(0.2 * radius, 0.008 * size)
    viz["ftarm/tip_locked"].set_object(mg.Sphere(marker), _overlay(LOCKED_COLOR))
    viz["ftarm/tip_healthy"].set_object(mg.Sphere(0.8 * marker), _overlay(GHOST_COLOR))
    anim = Animation(default_framerate=steps / period)
    for k in range(steps + 1):
        placed = stage.placements(locked.q[k])
        with anim.at_frame(viz, k) as frame:
            for i, node in enumerate(stage.nodes):
                if i in copies:
                    _key_pose(frame[copies[i]], stage.solid_transform(i, placed[i]))
                else:
                    _key_pose(frame[node], stage.pin_transform(i, placed[i]))
            _key_pose(frame["ftarm/tip_locked"], _homogeneous(np.eye(3), locked.tip[k]))
        placed = stage.placements(healthy.q[k])
        with anim.at_frame(viz, k) as frame:
            for i, path in ghosts.items():
                _key_pose(frame[path], stage.solid_transform(i, placed[i]))
            _key_pose(frame["ftarm/tip_healthy"], _homogeneous(np.eye(3), healthy.tip[k]))
    viz["ftarm/tip_locked"].set_transform(_homogeneous(np.eye(3), info.tip))
    viz["ftarm/tip_healthy"].set_transform(_homogeneous(np.eye(3), info.tip))
    result = CircleInfo(
        scene=info, radius=radius, period=period, axes=axes, locked=locked, healthy=healthy
    )
    extent = np.vstack([stage.arm_points(info.q), ring])
    _frame_camera(viz, extent)
    _set_legend(viz, [(0.0, _FOREVER, result.legend())])
    viz.set_animation(anim, play=True, repetitions=_REPEAT)
    return result


# -- pages -----------------------------------------------------------------------------------

_FETCH = re.compile(
    r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)\s*'
    r"\.then\(res => res\.arrayBuffer\(\)\)\s*"
    r"\.then\(buffer => viewer\.handle_command_bytearray\(new Uint8Array\(buffer\)\)\);"
)

_DECODER = """
function ftarmBytes(text) {
  var raw = atob(text), out = new Uint8Array(raw.length);
  for (var i = 0; i < raw.length; i++) { out[i] = raw.charCodeAt(i); }
  return out;
}
"""

_LEGEND_PAGE = """
<div id="ftarm-legend"></div>
<style>
#ftarm-legend { position: absolute; bottom: 10px; left: 10px; z-index: 10; display: none;
  max-width: 64em; padding: 8px 12px; border-radius: 6px; pointer-events: none;
  background: rgba(255, 255, 255, 0.9); box-shadow: 0 1px 4px rgba(0, 0, 0, 0.25);
  color: #111; font: 13px/1.45 "DejaVu Sans", Helvetica, Arial, sans-serif; }
#ftarm-legend .sw { display: inline-block; width: 0.9em; height: 0.9em; margin-right: 0.45em;
  vertical-align: -0.1em; border-radius: 2px; }
</style>
<script>
(function () {
  var path = %PATH%, box = document.getElementById("ftarm-legend"), shown = null;
  function entries() {
    try { return viewer.scene_tree.find(path).object.%PROPERTY% || []; }
    catch (e) { return []; }
  }
  var match = /(?:^#|&)t=([0-9.]+)/.exec(location.hash);
  if (match && viewer.animator.actions.length) {
    var t = parseFloat(match[1]);
    viewer.animator.pause();
    viewer.animator.seek(t);
    viewer.animator.display_progress(t);
  }
  function update() {
    var list = entries(), t = viewer.animator.time || 0, pick = null;
    for (var i = 0; i < list.length; i++) {
      if (t >= list[i].t0 && t < list[i].t1) { pick = i; break; }
    }
    if (pick === null && list.length) { pick = list.length - 1; }
    if (pick !== shown) {
      box.innerHTML = pick === null ? "" : list[pick].html;
      box.style.display = pick === null ? "none" : "block";
      shown = pick;
    }
    requestAnimationFrame(update);
  }
  update();
})();
</script>
"""


def page_html(viz: Any, *, title: str = "ftarm") -> str:
    """The self-contained HTML page of ``viz``'s scene.

    It is meshcat's static page (the viewer's JavaScript inlined, every command, meshes
    included, embedded as base64 msgpack) with three changes: the commands are decoded and
    run in order, synchronously, instead of through ``fetch`` of ``data:`` URLs; the
    scene's legend is shown in a box at the top left; and ``#t=SECONDS`` in the address
    pauses an animation at that time.

    Args:
        viz: A visualiser from :func:`offline_visualizer` or :func:`start_server` (any
            meshcat visualiser that can produce ``static_html()``).
        title: The page title.
    """
    page = viz.static_html().lstrip()
    page, count = _FETCH.subn(r'viewer.handle_command_bytearray(ftarmBytes("\1"));', page)
    if count:
        page = page.replace(
            "var viewer = new MeshCat.Viewer(", _DECODER + "var viewer = new MeshCat.Viewer(", 1
        )
    path = [*viz.path.entries, *_LEGEND_NODE.split("/")]
    legend = _LEGEND_PAGE.replace("%PATH%", json.dumps(path)).replace(
        "%PROPERTY%", _LEGEND_PROPERTY
    )
    page = page.replace("<title>MeshCat</title>", f"<title>{html.escape(title)}</title>", 1)
    head, sep, tail = page.rpartition("</body>")
    return (head + legend + sep + tail) if sep else page + legend


def export_html(
    viz: Any, path: str | os.PathLike[str], *, title: str = "ftarm", force: bool = True
) -> Path:
    """Write ``viz``'s scene as one self-contained HTML page (see :func:`page_html`).

    The page needs no network: the viewer's JavaScript and every mesh are inside. The file
    is written atomically (a temporary file beside it, then renamed).

    Args:
        viz: The visualiser.
        path: Destination file.
        title: The page title.
        force: Replace an existing file.

    Returns:
        The destination path.

    Raises:
        OutputError: if the file exists (and ``force`` is false) or cannot be written.
    """
    return atomic_write(path, page_html(viz, title=title), force=force)


def decode_page_commands(page: str) -> list[dict[str, Any]]:
    """The meshcat commands embedded in a page written by :func:`export_html` (for tests)."""
    found = re.findall(r'ftarmBytes\("([A-Za-z0-9+/=]*)"\)', page)
    found += re.findall(r'base64,([A-Za-z0-9+/=]+)"\)', page)
    return [umsgpack.unpackb(base64.b64decode(text)) for text in found]


# -- rendering in a browser -----------------------------------------------------------------

#: Flags of the headless Chromium screenshot (WebGL through SwiftShader, no network at all).
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    "--host-resolver-rules=MAP * ~NOTFOUND",
)


def chromium_binary() -> str | None:
    """Path of a Chromium (or Chrome) binary, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    return None


def screenshot(
    page: str | os.PathLike[str],
    png: str | os.PathLike[str],
    *,
    size: tuple[int, int] = (1024, 768),
    budget_ms: int = 8000,
    fragment: str = "",
    timeout: float = 120.0,
) -> Path:
    """Render a page in headless Chromium and save a PNG, atomically.

    Args:
        page: The HTML file.
        png: Destination PNG.
        size: Window size [px].
        budget_ms: Virtual time the page gets before the shot [ms].
        fragment: Address fragment, e.g. ``"t=3.0"`` to pause an animation at 3 s.
        timeout: Wall-clock limit [s].

    Returns:
        The PNG path.

    Raises:
        ViewerError: if Chromium is missing or writes no image.
    """
    binary = chromium_binary()
    if binary is None:
        raise ViewerError("Chromium is not installed (Debian: apt-get install chromium)")
    url = Path(page).resolve().as_uri() + (f"#{fragment}" if fragment else "")
    dest = Path(png)
    with tempfile.TemporaryDirectory(prefix="ftarm-chromium-") as tmp:
        shot = Path(tmp, "shot.png")
        cmd = [
            binary,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={tmp}/profile",
            f"--screenshot={shot}",
            f"--window-size={size[0]},{size[1]}",
            f"--virtual-time-budget={budget_ms}",
            url,
        ]
        try:
            run = subprocess.run(cmd, capture_output=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            raise ViewerError(f"Chromium did not finish within {timeout:g} s") from None
        if not shot.is_file():
            tail = run.stderr.decode("utf-8", "replace").strip().splitlines()[-3:]
            raise ViewerError(f"Chromium wrote no screenshot: {' / '.join(tail)}")
        atomic_write(dest, shot.read_bytes())
    return dest
