r"""Structural fault intolerance: joints whose failure leaves the task singular at every pose.

Some arms cannot survive a particular failure anywhere in their workspace, whatever their
redundancy. For a 7-joint arm with a spherical shoulder and a spherical wrist (S-R-S, the
layout of the KUKA iiwa), locking the elbow leaves the 6-D pose task singular at every pose:
the axes of the other joints all pass through the shoulder point or the wrist point, so the
distance between the two cannot change. A pose search on such an arm can only find rounding
noise; the finding that matters is the architecture's.

**Test.** The locked Jacobian :math:`{}^fJ(q)` is analytic in ``q``, so if it is rank
deficient on a set of poses of positive measure it is rank deficient everywhere; and if it
has full rank somewhere, the poses where it does not form a set of measure zero, which
random samples miss. ftarm measures :math:`{}^f\sigma_m / \sigma_1` at
:data:`STRUCTURE_SAMPLES` scrambled Sobol poses within the joint limits (uniform random poses
from NumPy for the one-pose commands, which then load neither SciPy's statistics nor the
compiled kernels: any sample of positive density will do) and calls joint f
*structurally intolerant* when the largest value stays at most :data:`STRUCTURE_RTOL`. That
tolerance is far above rounding (values of a correctly written S-R-S model are exactly 0, and
those of a URDF that writes pi/2 as 1.57079632679 are about 1e-12), it covers URDFs whose
angles are written to five or six digits, and it is far below the smallest maximum of any
healthy registry arm (about 0.03).

**Explanation.** Where one can be derived from the joint axes (read from the spatial
Jacobian: a revolute column ``(v, ω)`` is the line through ``tip - (v × ω)/|ω|²`` along
``ω``), it is given: in the pose task, all other axes meeting in one or two points, or all
parallel; in the position task, all other axes meeting in one point or all parallel.
Otherwise the explanation gives the numerical rank that is left.

**Nearly intolerant.** A description that puts an axis a fraction of a millimetre off the
point the others meet in (rtb-data's KUKA iiwa 14: joints a2 and a4 0.436 mm off the axis)
passes the exact test, yet every pose search on it finds only what that offset allows
(``f_sigma_m / sigma_1`` at most 2.4e-4 for the iiwa's elbow, where the smallest maximum of a
healthy registry arm is 0.03). A joint whose largest value over the samples is above
:data:`STRUCTURE_RTOL` but at most :data:`NEAR_STRUCTURE_RTOL` is called *nearly
structurally intolerant*: a warning, not a verdict (the search still runs), with the pattern
the axes follow to within the offset, found by the same geometry at a loose tolerance, and the
offset's size.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm._kernels import Method
from ftarm.arm.arm import Arm
from ftarm.measures.locked import fault_tolerance

#: Poses sampled by the structural test.
STRUCTURE_SAMPLES = 2048

#: A joint is structurally intolerant when its f_sigma_m / sigma_1 stays at most this at every
#: sampled pose; the healthy arm "never spans the task" when sigma_m / sigma_1 does.
STRUCTURE_RTOL = 1e-6

#: A joint is nearly structurally intolerant when its largest f_sigma_m / sigma_1 lies above
#: STRUCTURE_RTOL and at most this: 15 times below the smallest maximum of a healthy redundant
#: registry arm (0.031, baxter_left_arm in the pose task), 8 times above rtb-data's iiwa elbow
#: (2.4e-4, axes 0.44 mm off).
NEAR_STRUCTURE_RTOL = 2e-3

#: Seed of the structural test's samples (fixed: the finding belongs to the arm).
STRUCTURE_SEED = 0

#: Poses at which the geometric explanation must hold.
_GEOMETRY_POSES = 8

_POSE_ROWS = (0, 1, 2, 3, 4, 5)
_POSITION_ROWS = (0, 1, 2)


@dataclass(frozen=True)
class Structure:
    """What an arm's architecture allows, before any search.

    Attributes:
        joint_names: The arm joints.
        task: The task's name.
        m: Task dimension.
        n: Number of joints.
        samples: Poses sampled (0 when the arm is not redundant: nothing to sample).
        rtol: The relative tolerance of the test.
        spans_task: Whether the healthy arm reaches ``sigma_m / sigma_1 > rtol`` somewhere.
        max_locked_ratio: Largest ``f_sigma_m / sigma_1`` over the samples, for each joint.
        intolerant: Joints whose failure leaves the task singular at every sampled pose (only
            for a redundant arm that spans the task).
        reasons: One sentence per intolerant joint: why, where it can be derived.
        nearly: Joints whose largest ratio is above ``rtol`` but at most
            :data:`NEAR_STRUCTURE_RTOL` (only for a redundant arm that spans the task).
        near_reasons: One sentence per nearly intolerant joint.
    """

    joint_names: tuple[str, ...]
    task: str
    m: int
    n: int
    samples: int
    rtol: float
    spans_task: bool
    max_locked_ratio: NDArray[np.float64]
    intolerant: tuple[int, ...]
    reasons: tuple[str, ...]
    nearly: tuple[int, ...] = ()
    near_reasons: tuple[str, ...] = ()

    @property
    def redundant(self) -> bool:
        """Whether the arm has more joints than task dimensions."""
        return self.n > self.m

    @property
    def structurally_intolerant(self) -> tuple[str, ...]:
        """Names of the intolerant joints."""
        return tuple(self.joint_names[i] for i in self.intolerant)

    @property
    def nearly_intolerant(self) -> tuple[str, ...]:
        """Names of the nearly intolerant joints."""
        return tuple(self.joint_names[i] for i in self.nearly)

    @property
    def near_warning(self) -> str | None:
        """One line on the nearly intolerant joints, or ``None``."""
        return "; ".join(self.near_reasons) if self.nearly else None

    @property
    def fatal(self) -> bool:
        """Whether the worst single failure leaves the task singular at every pose."""
        return not self.redundant or not self.spans_task or bool(self.intolerant)

    @property
    def explanation(self) -> str | None:
        """One line saying why the worst case is 0 everywhere, or ``None`` when it is not."""
        if not self.redundant:
            return (
                f"not redundant: n = {self.n} joints for an m = {self.m} task, so any failure "
                "leaves the task singular"
            )
        if not self.spans_task:
            return (
                f"the arm never spans the {self.task} task: sigma_m <= {_short(self.rtol)} "
                f"sigma_1 at all {self.samples} sampled poses, with or without a failure"
            )
        if self.intolerant:
            return "; ".join(self.reasons)
        return None

    def to_dict(self) -> dict[str, Any]:
        """The JSON keys ``structurally_intolerant``, ``structural_explanation``,
        ``nearly_intolerant`` and ``near_structural_warning``."""
        return {
            "structurally_intolerant": list(self.structurally_intolerant),
            "structural_explanation": self.explanation,
            "nearly_intolerant": list(self.nearly_intolerant),
            "near_structural_warning": self.near_warning,
        }


def _short(x: float) -> str:
    """``1e-6`` rather than Python's ``1e-06``."""
    return f"{x:g}".replace("e-0", "e-").replace("e+0", "e+")


# -- geometry ----------------------------------------------------------------------------------


def axis_lines(
    spatial: NDArray[np.float64], prismatic: NDArray[np.bool_]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Joint axes as lines, from a spatial Jacobian ``(6, n)`` in ``LOCAL_WORLD_ALIGNED``.

    A revolute column ``(v, ω)`` with ``v = ω × (tip - o)`` is the line through
    ``o' = tip - (v × ω)/|ω|²`` along ``ω``. Prismatic columns get a NaN point.

    Returns:
        ``(directions (n, 3) unit, points (n, 3) relative to the tip [m])``.
    """
    v = spatial[:3].T
    w = spatial[3:].T
    norm2 = np.sum(w * w, axis=1)
    rev = ~np.asarray(prismatic, dtype=bool) & (norm2 > 0)
    safe = np.where(rev, norm2, 1.0)
    points = np.where(rev[:, None], -np.cross(v, w) / safe[:, None], np.nan)
    along = np.where(rev[:, None], w, v)
    size = np.linalg.norm(along, axis=1)
    return along / np.maximum(size, 1e-300)[:, None], points


def _line_distance(p: NDArray[np.float64], d: NDArray[np.float64], x: NDArray[np.float64]) -> float:
    r = x - p
    return float(np.linalg.norm(r - (r @ d) * d))


def _meeting_points(
    dirs: NDArray[np.float64], points: NDArray[np.float64], joints: Sequence[int], tol: float
) -> list[tuple[NDArray[np.float64], frozenset[int]]]:
    """Points where at least two of the given axes meet, and every axis through each."""
    found: list[tuple[NDArray[np.float64], frozenset[int]]] = []
    for a, i in enumerate(joints):
        for j in joints[a + 1 :]:
            cross = np.cross(dirs[i], dirs[j])
            s = float(np.linalg.norm(cross))
            if s < 1e-9:
                continue  # parallel: they meet at infinity, not in a point
            # closest points of the two lines
            r = points[j] - points[i]
            ti = float(np.dot(np.cross(r, dirs[j]), cross)) / s**2
            tj = float(np.dot(np.cross(r, dirs[i]), cross)) / s**2
            pi, pj = points[i] + ti * dirs[i], points[j] + tj * dirs[j]
            if np.linalg.norm(pi - pj) > tol:
                continue
            x = 0.5 * (pi + pj)
            if any(np.linalg.norm(x - y) <= 10 * tol for y, _ in found):
                continue
            members = frozenset(
                k for k in joints if _line_distance(points[k], dirs[k], x) <= 10 * tol
            )
            found.append((x, members))
    return found


def _pattern(
    dirs: NDArray[np.float64], points: NDArray[np.float64], rest: list[int], tol: float
) -> tuple[str, tuple[frozenset[int], ...]] | None:
    """The geometric pattern of the remaining axes at one pose, if any."""
    every = frozenset(rest)
    meets = _meeting_points(dirs, points, rest, tol)
    for x, members in meets:
        if members == every:
            return ("tip" if np.linalg.norm(x) <= 10 * tol else "point", (members,))
    best = None
    for a, (_, g1) in enumerate(meets):
        for _, g2 in meets[a + 1 :]:
            if g1 | g2 == every and (best is None or len(g1) + len(g2) > sum(map(len, best))):
                best = (g1, g2)
    if best is not None:
        return ("two points", tuple(sorted(best, key=min)))
    if all(np.linalg.norm(np.cross(dirs[rest[0]], dirs[k])) < 1e-9 for k in rest):
        return ("parallel", (every,))
    return None


def _names(names: Sequence[str], joints: frozenset[int] | Sequence[int]) -> str:
    items = [names[k] for k in sorted(joints)]
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _sentence(
    kind: str,
    groups: tuple[frozenset[int], ...],
    rows: tuple[int, ...],
    f: int,
    names: Sequence[str],
    task: str,
) -> str | None:
    """The derived reason for a pattern in a pose or position task, or None."""
    head = f"locking {names[f]} leaves the {task} task singular at every pose"
    if rows == _POSE_ROWS:
        if kind in ("point", "tip"):
            return (
                f"{head}: the axes of the other joints all meet in one point, so they can only "
                "rotate the tool about it (at most 3 of the 6 pose directions)"
            )
        if kind == "two points":
            g1, g2 = groups
            text = (
                f"{head}: the axes of {_names(names, g1)} meet in one point and those of "
                f"{_names(names, g2)} in another, so the other joints span at most 5 of the 6 "
                "pose directions"
            )
            if max(g1) < f < min(g2):
                text += " (the distance between the two points cannot change)"
            return text
        if kind == "parallel":
            return (
                f"{head}: the axes of the other joints are all parallel, so the tool can only "
                "turn about that one direction (at most 3 of the 6 pose directions)"
            )
    if rows == _POSITION_ROWS:
        if kind == "tip":
            return f"{head}: the axes of the other joints all pass through the tip"
        if kind == "point":
            return (
                f"{head}: the axes of the other joints all meet in one point, so the tip can "
                "only move on a sphere about it (at most 2 of the 3 position directions)"
            )
        if kind == "parallel":
            return (
                f"{head}: the axes of the other joints are all parallel, so the tip can only "
                "move across them (at most 2 of the 3 position directions)"
            )
    return None


def explain(
    spatial: NDArray[np.float64],
    prismatic: NDArray[np.bool_],
    rows: tuple[int, ...],
    f: int,
    names: Sequence[str],
    length: float,
    task: str = "",
    rtol: float = STRUCTURE_RTOL,
) -> str | None:
    """A geometric reason why locking joint ``f`` leaves the task singular, if one holds.

    Args:
        spatial: Spatial Jacobians ``(B, 6, n)`` at a few poses [m/s, rad/s per unit].
        prismatic: Which joints are prismatic.
        rows: The task's rows of the spatial Jacobian.
        f: The locked joint.
        names: Joint names.
        length: Characteristic length [m]; axes meet when they pass within ``rtol * length``.
        task: The task's name, for the sentence.
        rtol: Relative tolerance.

    Returns:
        One sentence, or ``None`` when no pattern holds at every given pose.
    """
    n = spatial.shape[-1]
    rest = [k for k in range(n) if k != f]
    if not rest or np.any(np.asarray(prismatic)[rest]):
        return None
    tol = rtol * length
    found = None
    for J6 in spatial:
        dirs, points = axis_lines(J6, prismatic)
        pattern = _pattern(dirs, points, rest, tol)
        if pattern is None or (found is not None and pattern != found):
            return None
        found = pattern
    if found is None:
        return None
    return _sentence(found[0], found[1], rows, f, names, task or "given")


def _numeric_reason(
    jacobians: NDArray[np.float64],
    f: int,
    name: str,
    task: str,
    rtol: float,
    ratio: float,
    samples: int,
) -> str:
    """The rank that is left, when no geometric reason is derived."""
    m = jacobians.shape[-2]
    fJ = np.delete(jacobians, f, axis=-1)
    s = np.linalg.svd(fJ, compute_uv=False)
    s1 = np.linalg.svd(jacobians, compute_uv=False)[:, :1]
    rank = int(np.max(np.sum(s > rtol * s1, axis=-1)))
    return (
        f"locking {name} leaves the {task} task singular at every pose: the other joints span "
        f"at most {rank} of the {m} task directions (f_sigma_m / sigma_1 <= "
        f"{_short(float(f'{ratio:.1e}'))} at all {samples} sampled poses)"
    )


# -- the test ----------------------------------------------------------------------------------

_CACHE: dict[tuple[Any, ...], tuple[Any, Structure]] = {}


def structural_check(
    arm: Arm,
    *,
    samples: int = STRUCTURE_SAMPLES,
    seed: int = STRUCTURE_SEED,
    rtol: float = STRUCTURE_RTOL,
    method: Method = "auto",
) -> Structure:
    """Find the joints whose single failure leaves the arm's task singular at every pose.

    Args:
        arm: The arm and its task space.
        samples: Sobol poses within the joint limits.
        seed: Seed of the Sobol scrambling.
        rtol: Relative tolerance of ``sigma_1`` (see :data:`STRUCTURE_RTOL`).
        method: How the poses are drawn and measured (:data:`ftarm._kernels.Method`):
            ``"direct"`` draws uniform random poses with NumPy and measures them with
            Pinocchio and NumPy (about 0.2 s), which spares a one-pose command loading SciPy's
            statistics and the compiled kernels (about 1 s); otherwise scrambled Sobol poses
            and the kernels (about 0.05 s once loaded). The joints found and their
            explanations are the same; ``max_locked_ratio`` is a maximum over other poses.

    Returns:
        The :class:`Structure`. Results are cached per arm model, task, parameters and kind
        of sample (``"direct"`` or not).
    """
    key = (id(arm.kin), arm.task.rows, arm.task.length, samples, seed, rtol, method == "direct")
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is arm.kin:
        return hit[1]
    result = _check(arm, samples, seed, rtol, method)
    if len(_CACHE) >= 16:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = (arm.kin, result)
    return result


def _check(arm: Arm, samples: int, seed: int, rtol: float, method: Method) -> Structure:
    m, n = arm.m, arm.n

    def result(
        count: int,
        spans: bool,
        ratio: NDArray[np.float64],
        bad: tuple[int, ...],
        why: list[str],
        near: tuple[tuple[int, ...], list[str]] = ((), []),
    ) -> Structure:
        return Structure(
            arm.joint_names,
            arm.task.name,
            m,
            n,
            count,
            rtol,
            spans,
            ratio,
            bad,
            tuple(why),
            near[0],
            tuple(near[1]),
        )

    if n <= m:
        return result(0, True, np.zeros(n), (), [])
    if method == "direct":
        rng = np.random.default_rng(seed)
        Q = rng.uniform(arm.kin.lower, arm.kin.upper, (samples, n))
    else:
        Q = arm.sample(samples, seed)
    J = arm.jacobians(Q, method=method)
    ft = fault_tolerance(J, method=method, directions=False)
    s1 = ft.sigma[:, :1]
    safe = np.where(s1 > 0, s1, 1.0)
    ratio = np.where(s1 > 0, ft.locked_sigma_min / safe, 0.0).max(axis=0)
    spans = bool(np.max(np.where(s1[:, 0] > 0, ft.sigma[:, -1] / safe[:, 0], 0.0)) > rtol)
    intolerant = tuple(int(f) for f in np.flatnonzero(ratio <= rtol)) if spans else ()
    reasons = []
    if intolerant:
        few = Q[:_GEOMETRY_POSES]
        spatial = arm.spatial_jacobians(few, method=method)
        for f in intolerant:
            reason = explain(
                spatial,
                arm.kin.prismatic,
                arm.task.rows,
                f,
                arm.joint_names,
                arm.length,
                arm.task.name,
                rtol,
            )
            if reason is None:
                reason = _numeric_reason(
                    J[:64], f, arm.joint_names[f], arm.task.name, rtol, float(ratio[f]), samples
                )
            reasons.append(reason)
    near = _nearly(arm, Q, ratio, rtol, method) if spans else ((), [])
    return result(samples, spans, ratio, intolerant, reasons, near)


def _nearly(
    arm: Arm, Q: NDArray[np.float64], ratio: NDArray[np.float64], rtol: float, method: Method
) -> tuple[tuple[int, ...], list[str]]:
    """The nearly intolerant joints and one sentence for each (see the module's docstring)."""
    near = tuple(int(f) for f in np.flatnonzero((ratio > rtol) & (ratio <= NEAR_STRUCTURE_RTOL)))
    if not near:
        return (), []
    spatial = arm.spatial_jacobians(Q[:_GEOMETRY_POSES], method=method)
    reasons = []
    for f in near:
        name, count = arm.joint_names[f], len(Q)
        head = (
            f"locking {name} leaves the {arm.task.name} task nearly singular at every pose "
            f"(f_sigma_m / sigma_1 <= {_short(float(f'{ratio[f]:.1e}'))} at all {count} sampled "
            "poses)"
        )
        geometry = _near_geometry(arm, spatial, f)
        reasons.append(f"{head}: {geometry}" if geometry else head)
    return near, reasons


def _near_geometry(arm: Arm, spatial: NDArray[np.float64], f: int) -> str | None:
    """The pattern the other axes follow to within a small offset, and the offset [mm]."""
    args = (spatial, arm.kin.prismatic, arm.task.rows, f, arm.joint_names, arm.length)
    loose = explain(*args, arm.task.name, NEAR_STRUCTURE_RTOL)
    if loose is None:
        return None
    lo, hi = STRUCTURE_RTOL, NEAR_STRUCTURE_RTOL  # the tightest tolerance that still holds
    for _ in range(20):
        mid = float(np.sqrt(lo * hi))
        if explain(*args, arm.task.name, mid) is None:
            lo = mid
        else:
            hi = mid
    tail = loose.split(": ", 1)[1]
    miss = 10 * hi * arm.length  # an axis belongs to a point when it passes within 10 tol
    return f"{tail}, but for axes that miss by up to {miss * 1e3:.2g} mm"
