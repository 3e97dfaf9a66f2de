r"""When a position task's worst case is capped by the offset from the last axes to the tip.

Let ``w`` be the point where the last joint's axis meets (or comes closest to) the axis before
it: the wrist centre of a spherical wrist. Call *wrist joints* the revolute joints whose axes
pass through ``w`` (within :data:`WRIST_TOLERANCE`), and ``r = p_tip - w`` the offset from it
to the tip. A wrist joint ``j`` moves the tip only by turning about ``w``:
``v_tip,j = omega_j x r``, at most ``|r|`` m/s per rad/s.

Lock a subset ``f``. Split the columns left of the (unitless) task Jacobian into the other
joints' ``A`` and the wrist joints' ``B``. In a task direction ``u`` that the other joints
cannot move the tip along (``A^T u = 0``), only the wrist joints act, and

.. math:: {}_f\sigma_m \le \lVert {}_fJ^T u \rVert = \lVert B^T u \rVert
          = \lVert B_\omega^T (r \times u) \rVert / L \le \lvert r \rvert
          \lVert B_\omega \rVert / L.

For every unit ``u``, ``fσ_m <= ||fJ^T u||``; ftarm takes ``u`` in the directions the other
joints can hardly move the tip in (their singular values below :data:`NULL_TOLERANCE`; real
descriptions are spherical to a fraction of a millimetre), minimises ``||fJ^T u||`` there (the
smallest singular value of ``N^T fJ``, ``N`` an orthonormal basis of those directions), and
calls it the offset's cap when the wrist joints give at least :data:`WRIST_SHARE` of it
(squared). A longer tool raises it. It is the *active* cap when the worst case reaches it: an
elbow locked between a spherical shoulder and a spherical wrist leaves the direction from the
shoulder to the tip to the wrist alone, whatever the shoulder does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.measures.locked import DEFAULT_MAX_SUBSETS, locked_subsets

#: A singular value of the other joints' locked Jacobian below this share of its largest (or
#: of 1) counts as small: the directions they can hardly move the tip in (real descriptions
#: have shoulders that are spherical to a fraction of a millimetre).
NULL_TOLERANCE = 1e-2

#: Largest distance [m] from the wrist point to a wrist joint's axis.
WRIST_TOLERANCE = 1e-4

#: The least share of the cap's square the wrist joints give for the cap to be the offset's.
WRIST_SHARE = 0.99

#: The cap is active when the worst case is within this share of it.
ACTIVE_SHARE = 0.01


@dataclass(frozen=True)
class OffsetCap:
    """The bound the tip offset puts on a position task's worst case at one pose.

    Attributes:
        offset: Distance ``|r|`` [m] from the wrist point ``w`` to the tip.
        wrist: The point ``w`` in the world frame [m].
        cap: The bound on the worst case (unitless, like it); ``cap * L`` m/s per rad/s.
        subset: The locked joints (indices) whose cap it is.
        wrist_joints: The joints whose axes pass through ``w`` (indices).
        direction: The unit task direction only the wrist joints move the tip in, ``(m,)``.
        worst_case: The worst case at the pose (unitless).
        critical: The critical subset at the pose (indices): ``subset`` itself, or another one
            near-tied with it (the cap is met within :data:`ACTIVE_SHARE`).
        subset_value: The worst case with ``subset`` locked (unitless, at least
            ``worst_case``).
    """

    offset: float
    wrist: NDArray[np.float64]
    cap: float
    subset: tuple[int, ...]
    wrist_joints: tuple[int, ...]
    direction: NDArray[np.float64]
    worst_case: float
    critical: tuple[int, ...] = ()
    subset_value: float = float("nan")

    @property
    def active(self) -> bool:
        """Whether the worst case reaches the cap (within :data:`ACTIVE_SHARE`)."""
        return self.cap > 0 and self.worst_case >= (1 - ACTIVE_SHARE) * self.cap


def wrist_point(spatial: NDArray[np.float64], prismatic: NDArray[np.bool_]) -> NDArray[np.float64]:
    """The point ``w`` on the last joint's axis nearest the axis before it, relative to the tip.

    A revolute column of the tip's spatial Jacobian is ``(omega x (p - a), omega)``, so
    ``omega x v`` is the point of the axis nearest the tip, relative to it.

    Args:
        spatial: The tip's spatial Jacobian ``(6, n)`` (``LOCAL_WORLD_ALIGNED``).
        prismatic: Which joints are prismatic; the last one must be revolute.

    Returns:
        ``w - p_tip`` [m], ``(3,)``: the nearest point of the last axis to the tip when the
        joint before it is prismatic or its axis is parallel.
    """
    v, omega = spatial[:3, -1], spatial[3:, -1]
    a = np.cross(omega, v)  # the last axis: a + t omega
    if spatial.shape[1] < 2 or prismatic[-2]:
        return a
    v2, omega2 = spatial[:3, -2], spatial[3:, -2]
    b = np.cross(omega2, v2)
    cross = np.cross(omega, omega2)
    denom = float(cross @ cross)
    if denom < 1e-12:
        return a
    # the common perpendicular's foot on the last axis
    t = float(np.cross(b - a, omega2) @ cross) / denom
    return a + t * omega


def offset_cap(
    arm: Arm, q: ArrayLike, *, failures: int = 1, max_subsets: int = DEFAULT_MAX_SUBSETS
) -> OffsetCap | None:
    """The tightest cap the offset from the last axes to the tip puts on the worst case at ``q``.

    Args:
        arm: The arm; its task must have linear rows only (position, planar, ``x,y``, ...).
        q: The configuration [rad or m].
        failures: Joints locked at once.
        max_subsets: Cap on ``C(n, failures)``.

    Returns:
        The :class:`OffsetCap` of the locked subset with the smallest cap, or ``None`` when the
        task has angular rows, the last joint is prismatic, or no locked subset leaves the wrist
        point a direction it cannot move in.
    """
    task = arm.task
    prismatic = np.asarray(arm.kin.prismatic, dtype=bool)
    if task.has_angular or prismatic[-1]:
        return None
    qv = arm.check_q(q, within_limits=False)
    spatial = arm.spatial_jacobian(qv)
    w = wrist_point(spatial, prismatic)
    wrist = _wrist_joints(spatial, w, prismatic)
    J = task.apply(spatial, prismatic)
    best: tuple[float, tuple[int, ...], NDArray[np.float64]] | None = None
    values: dict[tuple[int, ...], float] = {}
    for subset in locked_subsets(arm.m, arm.n, failures, max_subsets):
        keep = [j for j in range(arm.n) if j not in subset]
        values[subset] = float(np.linalg.svd(J[:, keep], compute_uv=False)[-1])
        found = _subset_cap(J, [j for j in keep if j not in wrist], [j for j in keep if j in wrist])
        if found is not None and (best is None or found[0] < best[0]):
            best = (found[0], subset, found[1])
    if best is None:
        return None
    critical = min(values, key=values.__getitem__)
    worst = values[critical]
    return OffsetCap(
        offset=float(np.linalg.norm(w)),
        wrist=arm.tip_pose(qv)[1] + w,
        cap=best[0],
        subset=best[1],
        wrist_joints=wrist,
        direction=best[2],
        worst_case=worst,
        critical=critical,
        subset_value=values[best[1]],
    )


def _wrist_joints(
    spatial: NDArray[np.float64], w: NDArray[np.float64], prismatic: NDArray[np.bool_]
) -> tuple[int, ...]:
    """The joints whose axes pass through ``w`` (relative to the tip)."""
    n = spatial.shape[1]
    return tuple(j for j in range(n) if _passes_through(spatial[:, j], w, bool(prismatic[j])))


def _passes_through(column: NDArray[np.float64], w: NDArray[np.float64], prismatic: bool) -> bool:
    """Whether a revolute joint's axis (its tip Jacobian ``column``) passes through ``w``
    (relative to the tip)."""
    if prismatic:
        return False
    v, omega = column[:3], column[3:]
    return float(np.linalg.norm(np.cross(w - np.cross(omega, v), omega))) < WRIST_TOLERANCE


def _subset_cap(
    J: NDArray[np.float64], others: list[int], wrist: list[int]
) -> tuple[float, NDArray[np.float64]] | None:
    """The cap of one locked subset and its direction ``u``, or ``None`` when the other joints
    ``others`` move the tip well in every task direction, or do much of the moving along ``u``.

    The cap ``||fJ^T u||`` bounds the locked smallest singular value for any unit ``u``; it is
    the offset's when the wrist joints give at least :data:`WRIST_SHARE` of its square."""
    m = J.shape[0]
    U, s, _ = np.linalg.svd(J[:, others]) if others else (np.eye(m), np.zeros(0), None)
    scale = max(float(s[0]) if s.size else 0.0, 1.0)
    null = U[:, [i for i in range(m) if i >= s.size or s[i] < NULL_TOLERANCE * scale]]
    if null.shape[1] == 0:
        return None
    U_cap, s_cap, _ = np.linalg.svd(null.T @ J[:, others + wrist])
    # more such directions than joints: the tip cannot move along one of them at all
    cap = float(s_cap[-1]) if s_cap.size == null.shape[1] else 0.0
    u = null @ U_cap[:, -1]
    from_wrist = float(np.sum((u @ J[:, wrist]) ** 2))
    if cap > 0 and from_wrist < WRIST_SHARE * cap**2:
        return None
    return cap, u
