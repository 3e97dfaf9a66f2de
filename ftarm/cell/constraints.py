r"""What a usable pose satisfies: clearance from the arm itself and its cell, and limit margins.

:class:`Constraints` is the user's choice (a frozen options record); :func:`resolve` turns it
into :class:`ActiveConstraints` for one arm: the narrowed joint bounds and, with collisions,
the :class:`ClearanceConstraint` the pose search hands to SLSQP.

**Limit margins** narrow the bounds: joint i stays within
:math:`[l_i + m_i, u_i - m_i]`. The default :math:`m_i` is 5 % of the joint's range, capped at
0.1 (rad, or m for a prismatic joint); continuous joints have no limits and no margin.

**Clearance.** For every tested pair k (:mod:`ftarm.cell.collision`) with hull distance
:math:`d_k(q)`, the constraint is :math:`c_k(q) = s(d_k(q) - \delta) \ge 0` with the clearance
:math:`\delta` and the cap

.. math::

    s(x) = x \ (x \le b), \quad b + (x - b) - \frac{(x - b)^2}{2b} \ (b < x < 2b),
    \quad \tfrac{3}{2} b \ (x \ge 2b).

:math:`s` is the identity near the constraint's boundary, has a continuous derivative, and is
constant beyond :math:`2b`: a far pair is a constant, satisfied constraint with a zero
gradient, so SLSQP sees a fixed number of smooth constraints while only the pairs within
:math:`\delta + 2b` of contact (found by bounding spheres) cost a narrow-phase distance.
:math:`b` = :data:`BAND` = 25 mm is larger than the links' motion in one SLSQP step near
convergence, so a pair never jumps from "far" to "violated" unseen for long.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ftarm.cell.collision import Clearance, CollisionModel, arm_collision_model, has_geometry_source
from ftarm.cell.obstacles import Cell
from ftarm.checks import is_number
from ftarm.defaults import DEFAULT_CLEARANCE, LIMIT_MARGIN_CAP, LIMIT_MARGIN_SHARE, NOT_CHECKED
from ftarm.exceptions import InvalidInputError, LimitMarginError

if TYPE_CHECKING:
    from ftarm.arm.arm import Arm

#: Width b [m] of the band in which a pair's distance is seen exactly (constant beyond 2b).
BAND = 0.025

#: How far [m] beyond the band a pair may start and still be a constraint of a local run.
FOCUS_REACH = 0.3

#: Numerical slack [m]: the search keeps this much beyond the clearance, so that the pose it
#: returns is clear by the clearance itself despite SLSQP's tolerance.
SLACK = 1e-6


@dataclass(frozen=True)
class Constraints:
    """What a usable pose satisfies.

    Attributes:
        collisions: Test self-collision and the cell.
        clearance: Smallest distance between every tested pair [m].
        limit_margin: Distance from every joint limit [rad or m]; ``None``: 5 % of each
            joint's range, capped at 0.1 (0 when ``collisions`` is off, today's search).
        cell: The obstacles; ``None``: the description's default cell (a registry entry's
            table or a TOML's ``[cell]``), else the default floor through the base
            (:data:`~ftarm.cell.obstacles.DEFAULT_FLOOR`); ``NO_CELL`` for no obstacles
            (``--no-cell``).
        srdf: The SRDF; ``None``: the entry's (or MoveIt's rule without one).
    """

    collisions: bool = True
    clearance: float = DEFAULT_CLEARANCE
    limit_margin: float | None = None
    cell: Cell | None = None
    srdf: Path | None = None

    def __post_init__(self) -> None:
        c = self.clearance
        if not is_number(c, 0.0):
            raise InvalidInputError(f"the clearance must be a number >= 0 [m], got {c!r}")
        m = self.limit_margin
        if m is not None and (not is_number(m, 0.0)):
            raise InvalidInputError(f"the limit margin must be a number >= 0 [rad], got {m!r}")


#: Today's search: no collision test, no limit margin.
UNCONSTRAINED = Constraints(collisions=False, limit_margin=0.0)


def limit_margins(arm: Any, margin: float | None) -> NDArray[np.float64]:
    """Each joint's margin [rad or m]: ``margin``, or the default rule; 0 for continuous joints.

    Raises:
        LimitMarginError: for a margin of half a joint's range or more (exactly half would
            leave it no room at all: the search's bounds would be empty).
    """
    span = arm.kin.upper - arm.kin.lower
    if margin is None:
        out = np.minimum(LIMIT_MARGIN_SHARE * span, LIMIT_MARGIN_CAP)
    else:
        out = np.full(arm.n, float(margin))
    out = np.where(arm.kin.continuous, 0.0, out)
    for i in np.flatnonzero((out > 0.5 * span) | ((out > 0) & (out >= 0.5 * span))):
        raise LimitMarginError(
            f"a limit margin of {out[i]:g} leaves no room for {arm.joint_names[i]}, whose range "
            f"is [{arm.kin.lower[i]:.6g}, {arm.kin.upper[i]:.6g}] (half of it: {span[i] / 2:.6g})",
            joint=arm.joint_names[i],
            margin=float(out[i]),
            half_range=float(span[i] / 2),
        )
    return out


def soft_cap(
    x: NDArray[np.float64], band: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The cap s(x) of the module docstring and its derivative, elementwise."""
    over = np.clip(x - band, 0.0, band)
    value = np.where(x <= band, x, band + over - over**2 / (2 * band))
    value = np.where(x >= 2 * band, 1.5 * band, value)
    slope = np.where(x <= band, 1.0, np.where(x >= 2 * band, 0.0, 1.0 - over / band))
    return value, slope


class ClearanceConstraint:
    """The clearance constraints of one arm, ``c(q) >= 0`` with one entry per tested pair.

    :meth:`focus` limits them, for one local run, to the pairs that start within
    :data:`FOCUS_REACH` of the band: the run keeps a fixed set of constraints, and a pose it
    returns is accepted only when every pair passes (:meth:`passes`); otherwise the run is
    repeated with every pair. An arm with hundreds of pairs (a humanoid's arm against its body)
    then gives SLSQP tens, not hundreds.
    """

    def __init__(self, model: CollisionModel, clearance: float, band: float = BAND) -> None:
        self.model = model
        self.clearance = float(clearance)
        self.band = band
        self._key: bytes | None = None
        self._value: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self._focus: NDArray[np.int64] | None = None

    @property
    def size(self) -> int:
        """Number of constraints (the pairs in focus; every tested pair without one)."""
        return self.model.n_pairs if self._focus is None else len(self._focus)

    def focus(self, q0: NDArray[np.float64] | None) -> None:
        """Keep the pairs whose bounding spheres at ``q0`` lie within the band plus
        :data:`FOCUS_REACH`; ``None``: every pair."""
        self._key = None
        if q0 is None:
            self._focus = None
            return
        reach = self.clearance + SLACK + 2 * self.band + FOCUS_REACH
        self._focus = np.flatnonzero(self.model.lower_bounds(q0) < reach)

    def evaluate(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(c (size,), dc/dq (size, n))``; the last evaluation is cached."""
        key = np.ascontiguousarray(q).tobytes()
        if key != self._key or self._value is None:
            target = self.clearance + SLACK
            d, grad = self.model.distances(
                q, within=target + 2 * self.band, gradients=True, pairs=self._focus
            )
            assert grad is not None
            if self._focus is not None:
                d, grad = d[self._focus], grad[self._focus]
            value, slope = soft_cap(np.minimum(d, 1e6) - target, self.band)
            self._value = (value, grad * slope[:, None])
            self._key = key
        return self._value

    def passes(self, q: NDArray[np.float64]) -> bool:
        """Whether every pair of ``q`` is clear by the clearance on the hulls, with half the
        slack (SLSQP may end a hair inside the slack, never inside the clearance)."""
        return self.model.is_clear(q, self.clearance + 0.5 * SLACK)


@dataclass
class ActiveConstraints:
    """:class:`Constraints` resolved for one arm.

    Attributes:
        options: What was asked.
        margins: Each joint's limit margin [rad or m].
        lower: Narrowed lower bounds [rad or m].
        upper: Narrowed upper bounds [rad or m].
        model: The collision model (the default one when collisions are off, for the report),
            or ``None`` for an arm without one (or without a pair to test).
        clearance: The clearance constraint, or ``None`` when collisions are off.
        checked: Whether the arm has collision geometry at all; without it, results say
            ``collisions: "not checked"`` and never ``clear``.
    """

    options: Constraints
    margins: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    model: CollisionModel | None
    clearance: ClearanceConstraint | None
    checked: bool = True

    def passes(self, q: NDArray[np.float64]) -> bool:
        """Whether ``q`` satisfies the clearance (bounds are the caller's)."""
        return self.clearance is None or self.clearance.passes(q)

    def report(self, arm: Any, q: NDArray[np.float64]) -> dict[str, Any]:
        """The keys a result reports about ``q``: distances, margins, the tip, the check."""
        exact: Clearance | None = None if self.model is None else self.model.check(q)
        hull: Clearance | None = None if self.model is None else self.model.check(q, exact=False)
        min_distance = _min_distance(exact)
        wanted = self.options.clearance if self.options.collisions else 0.0
        return {
            "min_distance": min_distance,
            "closest_pair": _closest_pair(exact),
            "witness_points": None if exact is None else exact.to_dict()["witness_points"],
            "limit_margin": smallest_margin(arm, q),
            "tip_position": [float(v) for v in arm.tip_pose(q)[1]],
            "clearance_check": {
                "geometry": "mesh" if self.checked else None,
                "clearance": wanted,
                "min_distance": min_distance,
                "hull_min_distance": _min_distance(hull),
                # null, not true, without collision geometry: nothing was checked
                "clear": (min_distance is None or min_distance >= wanted) if self.checked else None,
            },
            "constraints": self.describe(),
        }

    def describe(self) -> dict[str, Any]:
        """What was asked and the collision model: the ``constraints`` key of every result.

        ``collisions`` is whether they were constraints (``true``/``false``), or
        :data:`NOT_CHECKED` for an arm without collision geometry.
        """
        return {
            "collisions": self.options.collisions if self.checked else NOT_CHECKED,
            "clearance": self.options.clearance if self.options.collisions else None,
            "limit_margins": self.margins.tolist(),
            **({} if self.model is None else self.model.describe()),
        }


def _min_distance(check: Clearance | None) -> float | None:
    """The smallest distance of a check [m]; ``None`` without a check or without pairs."""
    return None if check is None or check.closest is None else check.min_distance


def _closest_pair(check: Clearance | None) -> list[str] | None:
    """The names of a check's closest pair; ``None`` without a check or without pairs."""
    return None if check is None or check.closest is None else list(check.closest.pair)


def smallest_margin(arm: Any, q: NDArray[np.float64]) -> float | None:
    """The smallest distance of a joint from its limits [rad or m]; ``None`` if none has limits."""
    bounded = ~arm.kin.continuous
    if not np.any(bounded):
        return None
    gap = np.minimum(q - arm.kin.lower, arm.kin.upper - q)
    return float(np.min(gap[bounded]))


def resolve(arm: Any, constraints: Constraints | None) -> ActiveConstraints:
    """Resolve the constraints for an arm (``None``: the defaults, :class:`Constraints()`).

    Raises:
        LimitMarginError: for a margin larger than half a joint's range.
        CollisionModelError, CellError: for an SRDF or a cell that cannot be used.
    """
    options = Constraints() if constraints is None else constraints
    margin = options.limit_margin
    if margin is None and not options.collisions:
        margin = 0.0
    margins = limit_margins(arm, margin)
    model: CollisionModel | None = None
    checked = False
    if has_geometry_source(arm.kin):  # an in-memory or MJCF model has no collision elements
        model = arm_collision_model(arm, cell=options.cell, srdf=options.srdf)
        checked = model.robot_objects > 0  # a URDF without <collision> elements has none
        if model.n_pairs == 0:
            model = None
    clearance = None
    if model is not None and options.collisions:
        clearance = ClearanceConstraint(model, options.clearance)
    return ActiveConstraints(
        options=options,
        margins=margins,
        lower=arm.kin.lower + margins,
        upper=arm.kin.upper - margins,
        model=model,
        clearance=clearance,
        checked=checked,
    )


__all__ = [
    "BAND",
    "DEFAULT_CLEARANCE",
    "LIMIT_MARGIN_CAP",
    "LIMIT_MARGIN_SHARE",
    "NOT_CHECKED",
    "UNCONSTRAINED",
    "ActiveConstraints",
    "ClearanceConstraint",
    "Constraints",
    "LimitMarginError",
    "limit_margins",
    "resolve",
    "smallest_margin",
    "soft_cap",
]


def portable_constraints(arm: Arm, active: ActiveConstraints) -> Constraints:
    """The constraints with the default cell and SRDF made explicit (those the collision model
    was built with), so that a worker, whose rebuilt arm may not know the entry it was loaded
    from, resolves the same ones."""
    from dataclasses import replace

    del arm  # the resolved model holds what the defaults gave for it
    options = active.options
    model = active.model
    if model is None:
        return options
    cell = model.cell if options.cell is None else options.cell
    srdf = model.srdf if options.srdf is None else options.srdf
    return replace(options, cell=cell, srdf=srdf)
