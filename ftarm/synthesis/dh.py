r"""Joint axes as lines in space, and the serial chain through them in modified DH parameters.

A revolute joint's Jacobian column depends only on its axis line at the pose: the unit
direction :math:`z_i` and any point :math:`P_i` on it give :math:`(z_i \times (p - P_i), z_i)`,
with p the tool point. A serial arm through given lines follows from consecutive common
normals, in the **modified** (proximal, Craig 1986) Denavit-Hartenberg convention: frame i
has its z axis on axis i and its origin :math:`O_i` at the foot of the common normal from
axis i to axis i + 1 (for the last joint: the foot of the perpendicular to the tool point);
its x axis runs along that normal. Then

.. math::  {}^{i-1}T_i = R_x(\alpha_{i-1})\,T_x(a_{i-1})\,R_z(\theta_i)\,T_z(d_i),
           \qquad \theta_i = \theta_i^0 + q_i,

and since :math:`R_z(q_i)` commutes with :math:`R_z(\theta_i^0) T_z(d_i)`, the URDF origin of
joint i is :math:`R_x(\alpha_{i-1}) T_x(a_{i-1}) R_z(\theta_i^0) T_z(d_i)` with axis z, and
``q = 0`` is the pose the lines describe (the *nominal* pose). The tool sits at
:math:`T_x(a_n)` in frame n.

Degenerate pairs: intersecting axes have :math:`a = 0` and x along :math:`z_i \times z_{i+1}`;
for parallel axes the common normal is not unique and ftarm takes the one through the foot
of the previous normal, so that :math:`d = 0` (planar arms lie in one plane). Coincident
consecutive axes have no serial realisation worth building and are reported as such.

Lengths here are in the units of the lines (the synthesis builds them with L = 1 and scales
the chain to the requested reach).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: Below this fraction of the reach (of L in the lines' own unit) a length counts as zero:
#: intersecting axes, no offset. Designs from an iterative solver meet their intersections
#: to about this precision; a micrometre in a metre-long arm changes no efficiency digit.
ZERO_LENGTH = 1e-6

#: Below this, two unit directions are parallel (|sin| of their angle).
PARALLEL_SIN = 1e-9


@dataclass(frozen=True)
class AxisLines:
    """Joint axes at the nominal pose, root to tip, and the tool point.

    Attributes:
        points: A point on each axis, shape ``(n, 3)`` [length units].
        directions: Unit direction of each axis (the positive sense of the joint), ``(n, 3)``.
        tool: The tool point, shape ``(3,)``.
    """

    points: NDArray[np.float64]
    directions: NDArray[np.float64]
    tool: NDArray[np.float64]

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.points.shape[0])

    def spatial_jacobian(self) -> NDArray[np.float64]:
        """Columns ``(z_i x (p - P_i), z_i)``, shape ``(6, n)`` (linear rows in length units)."""
        lever = self.tool[None, :] - self.points
        return np.vstack([np.cross(self.directions, lever).T, self.directions.T])

    def distances(self) -> NDArray[np.float64]:
        """Distance of each axis from the tool point, shape ``(n,)``."""
        lever = self.tool[None, :] - self.points
        along = np.sum(lever * self.directions, axis=1)
        return np.linalg.norm(lever - along[:, None] * self.directions, axis=1)

    def transformed(self, R: NDArray[np.float64], t: NDArray[np.float64]) -> AxisLines:
        """The lines moved by the rigid motion ``x -> R x + t``."""
        return AxisLines(self.points @ R.T + t, self.directions @ R.T, R @ self.tool + t)

    def scaled(self, factor: float) -> AxisLines:
        """The lines scaled about the origin (directions unchanged)."""
        return AxisLines(self.points * factor, self.directions.copy(), self.tool * factor)

    def permuted(self, order: NDArray[np.intp]) -> AxisLines:
        """The same lines with the joints in another chain order."""
        return AxisLines(self.points[order], self.directions[order], self.tool.copy())


@dataclass(frozen=True)
class DHRow:
    """One row of a modified DH table (Craig): the motion from frame i - 1 to frame i.

    Attributes:
        a: :math:`a_{i-1}`, common normal length from axis i - 1 to axis i [length].
        alpha: :math:`\\alpha_{i-1}`, angle from axis i - 1 to axis i about x [rad].
        d: :math:`d_i`, offset along axis i [length].
        theta: :math:`\\theta_i^0`, the joint angle at the nominal pose (q = 0) [rad].
    """

    a: float
    alpha: float
    d: float
    theta: float

    def scaled(self, factor: float) -> DHRow:
        """The row with lengths scaled."""
        return DHRow(self.a * factor, self.alpha, self.d * factor, self.theta)

    def to_dict(self) -> dict[str, float]:
        """JSON form (``a``, ``alpha``, ``d``, ``theta``)."""
        return {"a": self.a, "alpha": self.alpha, "d": self.d, "theta": self.theta}


def dh_transform(row: DHRow) -> NDArray[np.float64]:
    """The 4 x 4 transform :math:`R_x(\\alpha) T_x(a) R_z(\\theta) T_z(d)` of a row."""
    ca, sa = math.cos(row.alpha), math.sin(row.alpha)
    ct, st = math.cos(row.theta), math.sin(row.theta)
    return np.array(
        [
            [ct, -st, 0.0, row.a],
            [ca * st, ca * ct, -sa, -sa * row.d],
            [sa * st, sa * ct, ca, ca * row.d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_row(T: NDArray[np.float64]) -> tuple[DHRow, float]:
    """Decompose a transform into a modified DH row, and the residual of the decomposition.

    Returns:
        ``(row, residual)`` with ``residual = max |dh_transform(row) - T|`` (0 when ``T`` has
        the DH form: its x axis is the common normal).
    """
    R = T[:3, :3]
    t = T[:3, 3]
    alpha = math.atan2(-R[1, 2], R[2, 2])
    theta = math.atan2(-R[0, 1], R[0, 0])
    d = -math.sin(alpha) * t[1] + math.cos(alpha) * t[2]
    row = DHRow(a=float(t[0]), alpha=alpha, d=float(d), theta=theta)
    return row, float(np.max(np.abs(dh_transform(row) - T)))


def closest_points(
    p1: NDArray[np.float64],
    z1: NDArray[np.float64],
    p2: NDArray[np.float64],
    z2: NDArray[np.float64],
) -> tuple[float, float] | None:
    """Line parameters ``(s, t)`` of the common normal's feet ``p1 + s z1`` and ``p2 + t z2``.

    Returns:
        ``None`` when the lines are parallel (the common normal is not unique).
    """
    b = float(z1 @ z2)
    w = p1 - p2
    d = float(z1 @ w)
    e = float(z2 @ w)
    denom = 1.0 - b * b
    if denom <= PARALLEL_SIN**2:
        return None
    return (b * e - d) / denom, (e - b * d) / denom


def _perpendicular(z: NDArray[np.float64], hint: NDArray[np.float64]) -> NDArray[np.float64]:
    """A unit vector perpendicular to ``z``, as close to ``hint`` as possible."""
    x = hint - (hint @ z) * z
    if np.linalg.norm(x) < 1e-9:
        x = np.eye(3)[int(np.argmin(np.abs(z)))]
        x = x - (x @ z) * z
    return x / np.linalg.norm(x)


def dh_frames(lines: AxisLines) -> NDArray[np.float64]:
    """World frames of the modified DH convention at the nominal pose, shape ``(n, 4, 4)``.

    Frame i: z on axis i, origin at the foot of the common normal to axis i + 1 (for the last
    axis, the foot of the perpendicular from the tool point), x along that normal.

    Raises:
        ValueError: when two consecutive axes coincide (no serial link between them).
    """
    n = lines.n
    P, Z, tool = lines.points, lines.directions, lines.tool
    frames = np.zeros((n, 4, 4))
    prev_foot: NDArray[np.float64] | None = None
    prev_x = np.array([1.0, 0.0, 0.0])
    for i in range(n):
        z = Z[i]
        if i < n - 1:
            feet = closest_points(P[i], z, P[i + 1], Z[i + 1])
            if feet is None:  # parallel: the normal through the previous foot (d = 0)
                anchor = prev_foot if prev_foot is not None else tool
                s = float(z @ (anchor - P[i]))
                origin = P[i] + s * z
                other = P[i + 1] + float(Z[i + 1] @ (origin - P[i + 1])) * Z[i + 1]
            else:
                origin = P[i] + feet[0] * z
                other = P[i + 1] + feet[1] * Z[i + 1]
            gap = other - origin
            if np.linalg.norm(gap) > ZERO_LENGTH:
                x = gap / np.linalg.norm(gap)
            elif feet is not None:  # intersecting axes: a = 0, x along z_i x z_i+1
                x = np.cross(z, Z[i + 1])
                x = x / np.linalg.norm(x)
                if x @ prev_x < 0:
                    x = -x
            else:
                raise ValueError(f"axes {i + 1} and {i + 2} coincide")
            prev_foot = other
        else:
            origin = P[i] + float(z @ (tool - P[i])) * z
            gap = tool - origin
            x = gap / np.linalg.norm(gap) if np.linalg.norm(gap) > ZERO_LENGTH else None
            if x is None:
                x = _perpendicular(z, prev_x)
        frames[i, :3, 0] = x
        frames[i, :3, 1] = np.cross(z, x)
        frames[i, :3, 2] = z
        frames[i, :3, 3] = origin
        frames[i, 3, 3] = 1.0
        prev_x = x
    return frames


def _inverse(T: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


@dataclass(frozen=True)
class Chain:
    """A serial revolute chain at its nominal pose (q = 0), in modified DH form.

    Attributes:
        placements: Joint i's frame in joint i - 1's frame (joint 1 in the base frame, which
            is frame 1 at q = 0), shape ``(n, 4, 4)``; the joint axis is local z.
        tool: The tool frame in frame n, ``T_x(a_n)``, shape ``(4, 4)``.
        dh: The DH rows, root to tip.
        tool_offset: :math:`a_n`, the distance from the last axis to the tool point.
        dh_residual: Largest ``max |dh_transform(row) - placement|`` (0 up to rounding).
    """

    placements: NDArray[np.float64]
    tool: NDArray[np.float64]
    dh: tuple[DHRow, ...]
    tool_offset: float
    dh_residual: float

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.dh)

    def segments(self) -> NDArray[np.float64]:
        """The lengths of the links' straight pieces, root to tip, shape ``(2n - 1,)``.

        ``[a_1, |d_2|, a_2, |d_3|, ..., a_{n-1}, |d_n|, a_n]``: link i runs along the common
        normal (a_i) to axis i + 1, then along that axis (d_{i+1}); the tool link is a_n.
        """
        out = []
        for row in self.dh[1:]:
            out.extend([abs(row.a), abs(row.d)])
        out.append(abs(self.tool_offset))
        return np.array(out)

    @property
    def reach(self) -> float:
        """Length of the kinematic skeleton from joint 1 to the tool point (sum of segments).

        It bounds the distance from joint 1's origin to the tool point at any pose, and
        equals the largest such distance for a planar arm.
        """
        return float(np.sum(self.segments()))

    def coincident_pairs(self) -> list[int]:
        """Joints i (1-based) whose axis coincides with the axis of joint i + 1."""
        return [
            i + 1
            for i, row in enumerate(self.dh[1:])
            if abs(row.a) <= ZERO_LENGTH * max(self.reach, 1.0)
            and abs(math.sin(row.alpha)) <= PARALLEL_SIN
        ]

    def scaled(self, factor: float) -> Chain:
        """The chain with every length multiplied by ``factor``."""
        placements = self.placements.copy()
        placements[:, :3, 3] *= factor
        tool = self.tool.copy()
        tool[:3, 3] *= factor
        return Chain(
            placements=placements,
            tool=tool,
            dh=tuple(r.scaled(factor) for r in self.dh),
            tool_offset=self.tool_offset * factor,
            dh_residual=self.dh_residual * factor,
        )

    def frames(self, q: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """World frames of the links (base = frame 1 at q = 0) at ``q``, shape ``(n, 4, 4)``."""
        q = np.zeros(self.n) if q is None else np.asarray(q, dtype=float)
        out = np.zeros((self.n, 4, 4))
        T = np.eye(4)
        for i in range(self.n):
            c, s = math.cos(q[i]), math.sin(q[i])
            spin = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
            T = T @ self.placements[i] @ spin
            out[i] = T
        return out

    def spatial_jacobians(self, Q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Tool Jacobians ``(B, 6, n)`` in ``LOCAL_WORLD_ALIGNED`` at configurations ``(B, n)``.

        Batched NumPy forward kinematics (joint i: placement, then ``R_z(q_i)``). On a shared
        2-core machine this beats the compiled, threaded kernel for the few thousand poses
        that the synthesis measures at a time; the tests check it against Pinocchio.
        """
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        B, n = Q.shape
        R = np.broadcast_to(np.eye(3), (B, 3, 3)).copy()
        p = np.zeros((B, 3))
        axes = np.empty((B, n, 3))
        origins = np.empty((B, n, 3))
        c, s = np.cos(Q), np.sin(Q)
        for i in range(n):
            p = p + R @ self.placements[i, :3, 3]
            R = R @ self.placements[i, :3, :3]
            axes[:, i] = R[:, :, 2]
            origins[:, i] = p
            x, y = R[:, :, 0].copy(), R[:, :, 1].copy()
            R[:, :, 0] = x * c[:, i, None] + y * s[:, i, None]
            R[:, :, 1] = y * c[:, i, None] - x * s[:, i, None]
        tip = p + R @ self.tool[:3, 3]
        out = np.empty((B, 6, n))
        out[:, :3] = np.cross(axes, tip[:, None, :] - origins).transpose(0, 2, 1)
        out[:, 3:] = axes.transpose(0, 2, 1)
        return out


def chain_from_lines(lines: AxisLines) -> Chain:
    """The serial chain through ``lines``, expressed in frame 1 (the base frame).

    Raises:
        ValueError: when two consecutive axes coincide.
    """
    frames = dh_frames(lines)
    base_inv = _inverse(frames[0])
    local = np.einsum("ij,njk->nik", base_inv, frames)
    placements = np.zeros_like(local)
    placements[0] = np.eye(4)
    rows = [DHRow(0.0, 0.0, 0.0, 0.0)]
    residual = 0.0
    for i in range(1, lines.n):
        placements[i] = _inverse(local[i - 1]) @ local[i]
        row, res = dh_row(placements[i])
        rows.append(row)
        residual = max(residual, res)
    tool_local = _inverse(frames[-1]) @ np.append(lines.tool, 1.0)
    tool = np.eye(4)
    tool[:3, 3] = tool_local[:3]
    return Chain(
        placements=placements,
        tool=tool,
        dh=tuple(rows),
        tool_offset=float(tool_local[0]),
        dh_residual=max(residual, float(np.max(np.abs(tool_local[1:3])))),
    )
