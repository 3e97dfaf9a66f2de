r"""Which optimal Jacobians revolute joints can realise, and how (``docs/theory.md``, section 5).

A revolute joint with unit axis :math:`z_i` through the point :math:`P_i` moves the tool point
p with the Jacobian column :math:`(z_i \times (p - P_i)/L,\ z_i)`. Per task (with the
characteristic length L as the unit of length):

- ``planar`` (x, y): the column is :math:`\hat z \times d_i`, :math:`d_i = p - P_i`. Any column
  is realised, by the joint at :math:`P_i = p - (c_2, -c_1)` (or, with the axis reversed, at
  the point reflected through p). Every optimal design is an arm.
- ``position`` (x, y, z): any nonzero column c is realised by any axis :math:`z \perp c` through
  :math:`p - c \times z`: one free angle per joint.
- ``planar-pose`` (x, y, wz): the column is :math:`(\hat z \times d_i, \pm 1)`; the angular row is
  constant up to sign. An optimal design is realisable iff a sign vector s has
  :math:`N^T s = 0` (N: a null-space basis); equivalently the joints lie on a circle of radius
  :math:`\sqrt2 L` about p at angles :math:`\varphi_i` with
  :math:`\sum e^{i\varphi_i} = \sum e^{2i\varphi_i} = 0`.
- ``pose`` (6-D): the column is :math:`(z_i \times d_i, z_i)` with :math:`|z_i| = 1`, which forces
  :math:`\sigma^2 = n/3` and every axis at distance L from p. Solutions exist for n >= 8; for
  n = 7 the equations have none (numerical certificate in ``docs/theory.md``) and ftarm
  maximises the index over realisable columns instead.

The constrained tasks are solved over a parametrisation ``x -> J(x)`` of realisable columns:
exactly (Gauss-Newton on the optimality equations :math:`JJ^T = \sigma^2 I`,
:math:`\|j_i\|^2 = m\sigma^2/n`) where they can be met, else by the smoothed max-min of
:mod:`ftarm.measures.maxmin`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.tasks import ROW_NAMES, TASKS
from ftarm.measures.maxmin import exact_index, maximise_index
from ftarm.synthesis.dh import AxisLines

#: The tasks ftarm synthesises arms for, and their dimension m.
SYNTHESIS_TASKS: dict[str, int] = {"planar": 2, "planar-pose": 3, "position": 3, "pose": 6}

#: The optimality equations count as met below this residual (Frobenius, unitless).
EXACT_RESIDUAL = 1e-10

#: Gauss-Newton iterations per start; a start that has not cut its residual by a tenth in
#: the last few iterations has stalled away from a solution.
NEWTON_ITERATIONS = 60
STALL_WINDOW = 5
STALL_RATIO = 0.9

#: Starts tried per design before the equations count as unsolved.
ATTEMPTS = 4


def task_rows(task: str) -> list[int]:
    """Rows of the spatial Jacobian that ``task`` keeps."""
    return [ROW_NAMES.index(r) for r in TASKS[task]]


def task_jacobian(lines: AxisLines, task: str) -> NDArray[np.float64]:
    """The task Jacobian of ``lines`` with L = 1 (lengths in units of L), ``(m, n)``."""
    return lines.spatial_jacobian()[task_rows(task)]


def forced_sigma2(task: str, n: int) -> float | None:
    """The squared singular value an isotropic revolute design must have (None: free).

    ``planar-pose``: the angular row is all ones, so :math:`\\sigma^2 = n`; ``pose``: the
    angular block has trace n over three rows, so :math:`\\sigma^2 = n/3`.
    """
    if task == "planar-pose":
        return float(n)
    if task == "pose":
        return n / 3.0
    return None


# -- free-column tasks ------------------------------------------------------------------------


def planar_lines(columns: NDArray[np.float64], signs: NDArray[np.float64]) -> AxisLines:
    """Joints that realise the planar columns ``signs * columns`` (``(2, n)``), axes along +z."""
    c = columns * signs[None, :]
    n = c.shape[1]
    d = np.stack([c[1], -c[0], np.zeros(n)], axis=1)  # z x d = c
    return AxisLines(-d, np.tile([0.0, 0.0, 1.0], (n, 1)), np.zeros(3))


def position_lines(columns: NDArray[np.float64], angles: NDArray[np.float64]) -> AxisLines:
    """Joints that realise the position columns (``(3, n)``): axis i at ``angles[i]`` in
    the plane perpendicular to column i, through ``p - c_i x z_i``."""
    n = columns.shape[1]
    points = np.empty((n, 3))
    dirs = np.empty((n, 3))
    for i in range(n):
        c = columns[:, i]
        e1 = np.cross(c, np.eye(3)[int(np.argmin(np.abs(c)))])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(c, e1) / np.linalg.norm(c)
        z = math.cos(angles[i]) * e1 + math.sin(angles[i]) * e2
        dirs[i] = z
        points[i] = -np.cross(c, z)
    return AxisLines(points, dirs, np.zeros(3))


# -- constrained tasks: parametrisations of realisable columns ---------------------------------


@dataclass(frozen=True)
class Parametrisation:
    """Realisable revolute columns of a constrained task as a function of free parameters.

    Attributes:
        task: ``"planar-pose"`` or ``"pose"``.
        n: Number of joints.
    """

    task: str
    n: int

    @property
    def size(self) -> int:
        """Number of parameters: 2 per joint (planar-pose: d), 6 (pose: axis a, lever d)."""
        return (2 if self.task == "planar-pose" else 6) * self.n

    def random(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """A random start."""
        return rng.standard_normal(self.size)

    def jacobian(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The task Jacobian (L = 1), ``(m, n)``."""
        n = self.n
        if self.task == "planar-pose":
            d = x.reshape(n, 2)
            return np.vstack([-d[:, 1], d[:, 0], np.ones(n)])
        a = x[: 3 * n].reshape(n, 3)
        d = x[3 * n :].reshape(n, 3)
        z = a / np.linalg.norm(a, axis=1)[:, None]
        return np.vstack([np.cross(z, d).T, z.T])

    def pullback(self, x: NDArray[np.float64], G: NDArray[np.float64]) -> NDArray[np.float64]:
        """Gradient with respect to ``x`` of a function whose gradient in J is ``G``."""
        n = self.n
        if self.task == "planar-pose":
            return np.stack([G[1], -G[0]], axis=1).ravel()
        a = x[: 3 * n].reshape(n, 3)
        d = x[3 * n :].reshape(n, 3)
        norm = np.linalg.norm(a, axis=1)[:, None]
        z = a / norm
        gv, gz = G[:3].T, G[3:].T
        q = gz + np.cross(d, gv)  # d(z x d) = dz x d, so g_v . (dz x d) = (d x g_v) . dz
        ga = (q - np.sum(q * z, axis=1)[:, None] * z) / norm
        gd = np.cross(gv, z)
        return np.concatenate([ga.ravel(), gd.ravel()])

    def lines(self, x: NDArray[np.float64]) -> AxisLines:
        """The joint axes of ``x``, the tool point at the origin."""
        n = self.n
        if self.task == "planar-pose":
            d = x.reshape(n, 2)
            points = -np.column_stack([d, np.zeros(n)])
            return AxisLines(points, np.tile([0.0, 0.0, 1.0], (n, 1)), np.zeros(3))
        a = x[: 3 * n].reshape(n, 3)
        d = x[3 * n :].reshape(n, 3)
        z = a / np.linalg.norm(a, axis=1)[:, None]
        d_perp = d - np.sum(d * z, axis=1)[:, None] * z
        return AxisLines(-d_perp, z, np.zeros(3))


def optimality_residual(J: NDArray[np.float64], sigma2: float) -> NDArray[np.float64]:
    """Residuals of :math:`JJ^T = \\sigma^2 I` (upper triangle) and
    :math:`\\|j_i\\|^2 = m\\sigma^2/n`: zero exactly for an optimal design of that scale."""
    m, n = J.shape
    iu = np.triu_indices(m)
    gram = J @ J.T - sigma2 * np.eye(m)
    norms = np.sum(J * J, axis=0) - m * sigma2 / n
    return np.concatenate([gram[iu], norms])


def solve_optimal(
    param: Parametrisation,
    x0: NDArray[np.float64],
    sigma2: float,
    *,
    iterations: int = NEWTON_ITERATIONS,
) -> tuple[NDArray[np.float64], float]:
    """Solve the optimality equations over realisable columns (minimum-norm Gauss-Newton).

    The system is underdetermined (more parameters than equations) where it has solutions,
    so each step is the least-norm solution of the linearised equations, halved until the
    residual falls; the Jacobian of the residual is taken by central differences of
    ``J(x)`` (cheap, smooth).

    Returns:
        ``(x, residual norm)``; the equations are met when the residual is below
        :data:`EXACT_RESIDUAL`.
    """

    def residual(y: NDArray[np.float64]) -> NDArray[np.float64]:
        return optimality_residual(param.jacobian(y), sigma2)

    x = np.array(x0, dtype=float)
    r = residual(x)
    h = 1e-6
    history = [float(np.linalg.norm(r))]
    for _ in range(iterations):
        norm = history[-1]
        if norm < EXACT_RESIDUAL * 1e-2:
            break
        if len(history) > STALL_WINDOW and norm > STALL_RATIO * history[-1 - STALL_WINDOW]:
            break  # stalled at a residual that is not zero: no solution near here
        A = np.empty((r.size, x.size))
        for k in range(x.size):
            e = np.zeros_like(x)
            e[k] = h
            A[:, k] = (residual(x + e) - residual(x - e)) / (2 * h)
        step = np.linalg.lstsq(A, -r, rcond=None)[0]
        t = 1.0
        while t > 1e-6:
            trial = x + t * step
            rt = residual(trial)
            if np.linalg.norm(rt) < norm:
                x, r = trial, rt
                break
            t *= 0.5
        else:
            break
        history.append(float(np.linalg.norm(r)))
    return x, float(np.linalg.norm(r))


def best_realisable(
    param: Parametrisation, x0: NDArray[np.float64], failures: int = 1
) -> tuple[NDArray[np.float64], float]:
    """Maximise the index over realisable columns from ``x0``; return ``(x, exact index)``."""
    x = maximise_index(x0, param.jacobian, param.pullback, param.n, failures)
    return x, exact_index(param.jacobian(x), failures)


# -- the planar-pose sign condition -----------------------------------------------------------


def sign_vector(vt: NDArray[np.float64], m: int, tol: float = 1e-9) -> NDArray[np.float64] | None:
    """A sign vector s in the row space of the design ``vt[:m]`` (``N^T s = 0``), or None.

    A planar-pose design is realisable by revolute joints iff such an s exists
    (``docs/theory.md``): rotating the task frame so that its last row is
    :math:`s/\\sqrt n` makes every angular entry equal up to sign. Brute force over the
    :math:`2^{n-1}` vectors with :math:`s_1 = +1` (n <= 20).
    """
    n = vt.shape[1]
    N = vt[m:].T  # (n, n - m) null-space basis
    for tail in itertools.product((1.0, -1.0), repeat=n - 1):
        s = np.array((1.0, *tail))
        if np.linalg.norm(N.T @ s) <= tol * math.sqrt(n):
            return s
    return None


# -- the 6-D equations on frames: the certificate for n = 7 ----------------------------------


def _hat(w: NDArray[np.float64]) -> NDArray[np.float64]:
    W = np.zeros((*w.shape[:-1], 3, 3))
    W[..., 0, 1], W[..., 0, 2] = -w[..., 2], w[..., 1]
    W[..., 1, 0], W[..., 1, 2] = w[..., 2], -w[..., 0]
    W[..., 2, 0], W[..., 2, 1] = -w[..., 1], w[..., 0]
    return W


def _exp_so3(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices of rotation vectors ``(..., 3)`` (Rodrigues)."""
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    K = _hat(w)
    small = theta < 1e-12
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0, np.sin(safe) / safe)
    b = np.where(small, 0.5, (1 - np.cos(safe)) / safe**2)
    return np.eye(3) + a * K + b * (K @ K)


def pose_equations(frames: NDArray[np.float64]) -> NDArray[np.float64]:
    """The 21 entries of :math:`\\sum z z^T - \\tfrac n3 I`, :math:`\\sum v v^T - \\tfrac n3 I`
    (upper triangles) and :math:`\\sum v z^T`, for joint frames ``(n, 3, 3)`` whose columns are
    ``(v, w, z)``: zero exactly for an optimal 6-D design of revolute joints."""
    n = frames.shape[0]
    v, z = frames[:, :, 0], frames[:, :, 2]
    iu = np.triu_indices(3)
    return np.concatenate(
        [(z.T @ z - n / 3 * np.eye(3))[iu], (v.T @ v - n / 3 * np.eye(3))[iu], (v.T @ z).ravel()]
    )


def _pose_equations_jacobian(frames: NDArray[np.float64]) -> NDArray[np.float64]:
    """Derivatives of :func:`pose_equations` for the rotations ``R_i <- exp(w_i) R_i``."""
    n = frames.shape[0]
    v, z = frames[:, :, 0], frames[:, :, 2]
    iu = np.triu_indices(3)
    out = np.zeros((21, 3 * n))
    for k in range(3):
        e = np.eye(3)[k]
        dz, dv = np.cross(e, z), np.cross(e, v)
        for i in range(n):
            d1 = np.outer(dz[i], z[i])
            d2 = np.outer(dv[i], v[i])
            d3 = np.outer(dv[i], z[i]) + np.outer(v[i], dz[i])
            out[:, 3 * i + k] = np.concatenate([(d1 + d1.T)[iu], (d2 + d2.T)[iu], d3.ravel()])
    return out


def pose_equations_minimum(
    n: int, rng: np.random.Generator, *, iterations: int = 300
) -> tuple[float, NDArray[np.float64]]:
    """Least residual of the 6-D optimality equations reached from one random start.

    Levenberg-Marquardt over n joint frames (a rotation each, updated on the left by
    ``exp(w)``), with the analytic Jacobian of :func:`pose_equations`.

    Returns:
        ``(residual norm, frames (n, 3, 3))``.
    """
    q = rng.standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    w_, x_, y_, z_ = q.T
    R = np.stack(
        [
            np.stack(
                [1 - 2 * (y_**2 + z_**2), 2 * (x_ * y_ - z_ * w_), 2 * (x_ * z_ + y_ * w_)], -1
            ),
            np.stack(
                [2 * (x_ * y_ + z_ * w_), 1 - 2 * (x_**2 + z_**2), 2 * (y_ * z_ - x_ * w_)], -1
            ),
            np.stack(
                [2 * (x_ * z_ - y_ * w_), 2 * (y_ * z_ + x_ * w_), 1 - 2 * (x_**2 + y_**2)], -1
            ),
        ],
        axis=1,
    )
    r = pose_equations(R)
    f = float(r @ r)
    damping = 1e-3
    for _ in range(iterations):
        A = _pose_equations_jacobian(R)
        H, g = A.T @ A, A.T @ r
        if f < 1e-28 or np.linalg.norm(g) < 1e-15:
            break
        while True:
            step = -np.linalg.solve(H + damping * np.diag(np.diag(H) + 1e-12), g)
            trial = _exp_so3(step.reshape(n, 3)) @ R
            rt = pose_equations(trial)
            ft = float(rt @ rt)
            if ft < f:
                R, r, f = trial, rt, ft
                damping = max(damping / 3, 1e-12)
                break
            damping *= 4
            if damping > 1e12:
                return math.sqrt(f), R
    return math.sqrt(f), R


def pose_parameters(frames: NDArray[np.float64]) -> NDArray[np.float64]:
    """Parameters of :class:`Parametrisation` (pose) for joint frames with columns (v, w, z):
    axis ``a = z`` and lever ``d = v x z`` (so that ``z x d = v``)."""
    v, z = frames[:, :, 0], frames[:, :, 2]
    return np.concatenate([z.ravel(), np.cross(v, z).ravel()])
