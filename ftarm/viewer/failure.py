"""What one joint's failure leaves at a pose: the numbers a scene shows (no drawing).

:func:`failure_summary` computes a :class:`SceneInfo`: the measures of
:func:`ftarm.measures.locked.fault_tolerance`, the worst-case direction, and the position ellipsoids
of the healthy and of the failed arm.

The position ellipsoids use the first three rows of the tip's spatial Jacobian (tip velocity
[m/s] per unit joint velocity [rad/s or m/s]): for joint speeds of norm 1 the tip velocity
fills an ellipsoid with semi-axes ``sigma_i`` [m/s] along the left singular vectors ``u_i``.
They are drawn at one scale ``s`` [m per m/s], the same for both ellipsoids.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.arm.tasks import ROW_NAMES
from ftarm.exceptions import InvalidInputError
from ftarm.measures.locked import fault_tolerance
from ftarm.viewer.constants import (
    ARROW_COLOR,
    HEALTHY_COLOR,
    LOCKED_COLOR,
    LOCKED_LINK_COLOR,
    POLYTOPE_COLOR,
)
from ftarm.viewer.joints import joint_index, reach

#: Default size of the healthy ellipsoid's largest semi-axis, as a share of the arm's reach.
ELLIPSOID_SHARE = 0.15

#: The velocity polytope's farthest vertex is drawn this many times the healthy ellipsoid's
#: largest semi-axis from the tip.
POLYTOPE_SHARE = 1.5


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
        locked_color: Colour (``0xRRGGBB``) of the ellipsoid left after the failure and of
            its legend swatch: the scenes choose it against the arm's own colours
            (:func:`ftarm.viewer.colors.contrasting_color`).
        polytope: Vertices of the tip-velocity polytope left after the failure at the
            joints' velocity limits [m/s], ``(V, 3)`` (:mod:`ftarm.measures.capacity`), or
            ``None`` when the description gives no velocity limits.
        speed_left: Its inradius, the tool speed still guaranteed in every direction [m/s].
        polytope_scale: Its drawing scale [m drawn per m/s]: its farthest vertex is drawn at
            :data:`POLYTOPE_SHARE` times the healthy ellipsoid's largest semi-axis.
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
    locked_color: int = LOCKED_COLOR
    polytope: NDArray[np.float64] | None = field(default=None, repr=False)
    speed_left: float | None = None
    polytope_scale: float | None = None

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
            else "mostly rotation, so the arrow is the least axis of the ellipsoid left"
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
                self.locked_color,
            ),
            *self._polytope_legend(),
        ]

    def _polytope_legend(self) -> list[tuple[str, int | None]]:
        if self.polytope is None or self.speed_left is None or self.polytope_scale is None:
            return []
        return [
            (
                "tip velocities left at the joint speed limits (wireframe, drawn at 1 m/s = "
                f"{self.polytope_scale:.3g} m): {self.speed_left:.3g} m/s guaranteed in every "
                "direction",
                POLYTOPE_COLOR,
            )
        ]

    def legend_text(self) -> list[str]:
        """The legend as plain lines (for a terminal)."""
        return [text for text, _ in self.legend()]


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
        joint: The locked joint (name or 0-based index, as ``critical_joint``).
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
    direction = np.asarray(ft.directions[f], dtype=float)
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
    info = SceneInfo(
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
    return _with_polytope(info, arm, J6, f)


def _with_polytope(info: SceneInfo, arm: Arm, J6: NDArray[np.float64], f: int) -> SceneInfo:
    """``info`` with the post-failure velocity polytope of the tip, its inradius and drawing
    scale, when the description gives velocity limits (else as it is: no polytope drawn)."""
    from dataclasses import replace

    from ftarm.arm.model import velocity_limits
    from ftarm.exceptions import ModelError
    from ftarm.measures.capacity import velocity_zonotope

    try:
        v = velocity_limits(arm.kin).copy()
    except ModelError:
        return info
    v[f] = 0.0
    zonotope = velocity_zonotope(J6[:3], v)
    far = float(np.linalg.norm(zonotope.vertices, axis=1).max(initial=0.0))
    if zonotope.vertices.shape[0] < 4 or far <= 0:
        return info
    drawn = POLYTOPE_SHARE * float(info.healthy_radii[0]) * info.scale
    return replace(
        info,
        polytope=zonotope.vertices,
        speed_left=zonotope.inradius,
        polytope_scale=drawn / far,
    )


def _direction_text(u: NDArray[np.float64], rows: Sequence[str]) -> str:
    order = np.argsort(-np.abs(u))
    parts = [f"{u[i]:+.2f} {rows[i]}" for i in order if abs(u[i]) >= 0.15][:3]
    return " ".join(parts) or "-"
