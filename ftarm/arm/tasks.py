"""Task spaces: which rows of the tip's spatial Jacobian count, and in what units.

The arm layer computes the tip frame's 6 x n Jacobian in Pinocchio's ``LOCAL_WORLD_ALIGNED``
frame: rows ``x, y, z`` are the linear velocity of the tip point in world axes [m/s] and rows
``wx, wy, wz`` its angular velocity [rad/s], per unit joint velocity. A task keeps some rows.

Units: a task with both linear and angular rows mixes metres and radians, and singular values
of such a matrix depend on the unit of length. ftarm divides linear rows by a characteristic
length ``L`` [m] (a linear speed of ``L`` m/s counts as much as 1 rad/s), and multiplies the
columns of prismatic joints by ``L`` (a joint speed of ``L`` m/s counts as 1 unit). Every
entry is then unitless: revolute columns become ``(omega x r / L, omega)`` and prismatic
columns ``(axis, 0)``. ``L`` is always reported with the results.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.exceptions import InvalidInputError, suggest

#: Names of the six rows of the spatial Jacobian, in Pinocchio's order.
ROW_NAMES = ("x", "y", "z", "wx", "wy", "wz")

#: The named task spaces and their rows.
TASKS: dict[str, tuple[str, ...]] = {
    "position": ("x", "y", "z"),
    "orientation": ("wx", "wy", "wz"),
    "pose": ROW_NAMES,
    "planar": ("x", "y"),
    "planar-pose": ("x", "y", "wz"),
}


@dataclass(frozen=True)
class TaskSpace:
    """A task space: rows of the spatial Jacobian and the length that makes them unitless.

    Attributes:
        name: The task's name (``"pose"``, ...) or its row list (``"x,y,wz"``).
        rows: Indices into :data:`ROW_NAMES`.
        length: Characteristic length ``L`` [m] dividing the linear rows.
    """

    name: str
    rows: tuple[int, ...]
    length: float

    @property
    def m(self) -> int:
        """Task-space dimension."""
        return len(self.rows)

    @property
    def row_names(self) -> tuple[str, ...]:
        """Names of the kept rows, e.g. ``("x", "y", "wz")``."""
        return tuple(ROW_NAMES[i] for i in self.rows)

    @property
    def row_scale(self) -> NDArray[np.float64]:
        """Factor applied to each kept row: ``1/L`` for linear rows, 1 for angular ones."""
        return np.array([1.0 / self.length if i < 3 else 1.0 for i in self.rows])

    @property
    def has_linear(self) -> bool:
        """Whether any linear row is kept (so ``L`` matters)."""
        return any(i < 3 for i in self.rows)

    @property
    def has_angular(self) -> bool:
        """Whether any angular row is kept."""
        return any(i >= 3 for i in self.rows)

    def physical(self, value: float) -> dict[str, Any]:
        """A unitless singular value of this task's Jacobian in physical units.

        A singular value ``s`` of the task Jacobian bounds, per unit of joint speed (the
        Euclidean norm of the joint speeds [rad/s], a prismatic joint's ``L`` m/s counting as
        1), the tip's speed in every task direction: ``s * L`` m/s along any linear direction
        (the linear rows were divided by ``L``), ``s`` rad/s about any angular one. For the
        worst case this is the tip speed left in the weakest direction after the worst failure.

        Args:
            value: The unitless singular value (e.g. the worst case).

        Returns:
            ``{"linear": {"value", "unit"} or None, "angular": {"value", "unit"} or None,
            "value", "unit"}``: ``value`` and ``unit`` repeat the linear part when the task has
            linear rows, else the angular part.
        """
        s = float(value)
        linear = {"value": s * self.length, "unit": "m/s per rad/s"} if self.has_linear else None
        angular = {"value": s, "unit": "rad/s per rad/s"} if self.has_angular else None
        main = linear if linear is not None else angular
        assert main is not None  # a task keeps at least one row
        return {"linear": linear, "angular": angular, **main}

    def apply(
        self, spatial: NDArray[np.float64], prismatic: NDArray[np.bool_]
    ) -> NDArray[np.float64]:
        """Turn spatial Jacobians ``(..., 6, n)`` into task Jacobians ``(..., m, n)``.

        Args:
            spatial: Jacobians in ``LOCAL_WORLD_ALIGNED``, rows as :data:`ROW_NAMES`.
            prismatic: Which of the ``n`` joints are prismatic (their columns scale by ``L``).

        Returns:
            The unitless task Jacobians.
        """
        rows = list(self.rows)
        J = spatial if rows == list(range(6)) else np.take(spatial, rows, axis=-2)
        scale = self.row_scale[:, None]
        if prismatic.any():
            scale = scale * np.where(prismatic, self.length, 1.0)
        J = J * scale
        return J


def resolve_task(task: str, length: float) -> TaskSpace:
    """Build a :class:`TaskSpace` from a name or an explicit row list.

    Args:
        task: One of :data:`TASKS` or comma-separated row names from :data:`ROW_NAMES`
            (e.g. ``"x,y,wz"``), each at most once.
        length: Characteristic length ``L`` [m], positive and finite.

    Returns:
        The task space.

    Raises:
        InvalidInputError: for an unknown task, an unknown or repeated row, or a bad length.
    """
    try:
        L = float(length)
    except (TypeError, ValueError):
        raise InvalidInputError(
            f"the characteristic length must be a number, got {length!r}"
        ) from None
    if not np.isfinite(L) or L <= 0:
        raise InvalidInputError(
            f"the characteristic length must be a positive number of metres, got {length!r}"
        )
    key = str(task).strip().lower()
    if key in TASKS:
        rows = TASKS[key]
    elif "," in key or key in ROW_NAMES:
        rows = tuple(r.strip() for r in key.split(",") if r.strip())
        unknown = [r for r in rows if r not in ROW_NAMES]
        if unknown:
            raise InvalidInputError(
                f"unknown row {unknown[0]!r} in task {task!r}; rows are {', '.join(ROW_NAMES)}"
            )
        if len(set(rows)) != len(rows) or not rows:
            raise InvalidInputError(f"task {task!r} must list each row at most once")
    else:
        raise InvalidInputError(
            f"unknown task {task!r}; {suggest(key, TASKS)}, or a row list such as 'x,y,wz'"
        )
    order = tuple(sorted(ROW_NAMES.index(r) for r in rows))
    return TaskSpace(name=key, rows=order, length=L)
