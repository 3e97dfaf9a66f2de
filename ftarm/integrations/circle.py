"""The README's circle, on which the IK integrations are measured, and how they are measured.

``ftarm plan panda --path circle --size 0.05`` starts at the best pose of
``optimize_pose(panda, effort=1.0, seed=0)`` (:data:`BEST_POSE`, stored so that nothing here
searches) and follows a 5 cm circle in the xy plane that starts at its tip, the orientation
held, over 10 s (:func:`readme_circle`). The tests, ``scripts/bench/bench_pink_*.py`` and
``notebooks/06_pink_circle.ipynb`` all take the circle from here; :func:`start_circle` turns
it into another plane (the yz one has no forced crossing, docs/theory.md §12).

A motion is judged by its worst case measured densely (:func:`dense_worst_case`): a locked-joint
singularity crossed between two waypoints does not show at the waypoints, so the smallest
value at the waypoints alone depends on where they fall. Near :data:`CROSSINGS` the stretch of
self-motion the arm is on closes (``scripts/bench/bench_pink_crossings.py``, from the plain
motion's pose 0.1 s before), so no motion on it keeps the worst case above 0 there and the
smallest worst case a task can change is the one :func:`outside` them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ftarm.arm.arm import Arm
    from ftarm.failure.plan import TipPath

__all__ = [
    "BEST_POSE",
    "CROSSINGS",
    "CROSSING_WINDOW",
    "DURATION",
    "RADIUS",
    "dense_worst_case",
    "outside",
    "readme_circle",
    "start_circle",
]

#: ``optimize_pose(load_arm("panda"), effort=1.0, seed=0).q`` [rad] (worst case 0.0939).
BEST_POSE = np.array(
    [
        0.09481633546484411,
        -0.9737820402344377,
        1.1755666050035822,
        -2.6534708904459867,
        -2.1016615210974954,
        3.0196273693641946,
        0.6668073793057352,
    ]
)
BEST_POSE.setflags(write=False)

#: The circle's radius [m] and duration [s].
RADIUS = 0.05
DURATION = 10.0

#: When the stretch of self-motion the arm is on closes [s] (``bench_pink_crossings.py``:
#: 2.072 to 2.076 s and 7.492 to 7.496 s; within ftarm's default limit margins, ``--margins``,
#: 2.072 to 2.076 s, and 7.46 to 7.48 s with ``--window 6.9 7.7 --dt 0.02``), and how far
#: either side :func:`outside` leaves out [s]: the stretch's largest worst case is below 0.01
#: from 2.02 s and from 7.36 s.
CROSSINGS = (2.07, 7.49)
CROSSING_WINDOW = 0.2


def readme_circle(arm: Arm, waypoints: int = 200) -> TipPath:
    """The README's circle: 5 cm in the xy plane from the best pose's tip, its orientation
    held, over 10 s.

    Args:
        arm: The Panda (``ftarm.load_arm("panda")``, a pose task).
        waypoints: How many waypoints, the first at the best pose's tip.

    Returns:
        The :class:`~ftarm.failure.plan.TipPath`.
    """
    return start_circle(arm, "xy", waypoints)


def start_circle(arm: Arm, plane: str, waypoints: int = 200) -> TipPath:
    """The README's circle turned into another plane: 5 cm from the best pose's tip, its
    orientation held, over 10 s, starting along the plane's first axis
    (:func:`~ftarm.failure.plan.circle_path`).

    Args:
        arm: The Panda (``ftarm.load_arm("panda")``, a pose task).
        plane: ``"xy"`` (:func:`readme_circle`), ``"xz"`` or ``"yz"``.
        waypoints: How many waypoints, the first at the best pose's tip.

    Returns:
        The :class:`~ftarm.failure.plan.TipPath`.
    """
    import pinocchio as pin

    from ftarm.failure.plan import PLANES, circle_path

    R, p = arm.tip_pose(BEST_POSE)
    first = np.zeros(3)
    first[PLANES[plane][0]] = RADIUS
    return circle_path(
        arm,
        p - first,
        RADIUS,
        plane=plane,
        orientation=pin.rpy.matrixToRpy(R),
        waypoints=waypoints,
        duration=DURATION,
    )


def dense_worst_case(arm: Arm, Q: NDArray[np.float64], samples: int = 10) -> NDArray[np.float64]:
    """The worst case along a motion, ``samples`` poses per step between waypoints.

    The poses between two waypoints are interpolated linearly in joint space (what a pink step
    of constant velocity moves through).

    Args:
        arm: The arm.
        Q: The motion's configurations at the waypoints ``(N, n)`` [rad or m].
        samples: Poses per step, the waypoint included (1: the waypoints only).

    Returns:
        The worst case at ``(N - 1) * samples + 1`` poses, the waypoints at every
        ``samples``-th.
    """
    from ftarm.measures.locked import fault_tolerance

    Q = np.asarray(Q, dtype=float)
    share = np.arange(samples) / samples
    between = Q[:-1, None, :] + (Q[1:] - Q[:-1])[:, None, :] * share[None, :, None]
    poses = np.vstack([between.reshape(-1, Q.shape[1]), Q[-1:]])
    return np.asarray(fault_tolerance(arm.jacobians(poses, method="direct")).worst_case)


def outside(
    values: NDArray[np.float64],
    path: TipPath,
    crossings: Sequence[float] = CROSSINGS,
    window: float = CROSSING_WINDOW,
) -> NDArray[np.float64]:
    """The dense values of :func:`dense_worst_case` more than ``window`` from every crossing.

    Args:
        values: The worst case at ``(N - 1) * samples + 1`` poses along the path.
        path: The path (its first and last times).
        crossings: The times to leave out [s].
        window: How far either side of each [s].

    Returns:
        The values at the other poses.
    """
    t = np.linspace(float(path.time[0]), float(path.time[-1]), len(values))
    keep = np.ones(len(values), dtype=bool)
    for crossing in crossings:
        keep &= np.abs(t - crossing) > window
    return np.asarray(values)[keep]
