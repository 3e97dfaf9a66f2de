"""Resolved-rate motion: the tip around a small circle, with one joint frozen or none.

:func:`track_circle` moves the joints by the pseudo-inverse of ``fJ`` (the task Jacobian
without the frozen joint's column) and records a :class:`CircleTrack`; :class:`CircleInfo`
is what :func:`ftarm.viewer.animate_circle` shows of two such motions. Pure maths, no meshcat.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.exceptions import InvalidInputError
from ftarm.viewer.constants import GHOST_COLOR, LOCKED_COLOR, LOCKED_LINK_COLOR, TARGET_COLOR
from ftarm.viewer.failure import SceneInfo

#: Singular values of ``fJ`` below this share of its largest are ignored by the pseudo-inverse.
PINV_RCOND = 1e-3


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
    if frames < 2:
        raise InvalidInputError(f"a circle needs at least 2 frames, got {frames}")
    if substeps < 1:
        raise InvalidInputError(f"substeps must be at least 1, got {substeps}")
    if not (math.isfinite(period) and period > 0):
        raise InvalidInputError(f"the period must be a positive number of seconds: {period}")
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
