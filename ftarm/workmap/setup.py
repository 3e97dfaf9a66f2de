"""What every chunk of a map shares, the map's constants, and the arm and constraints each
process builds once."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.arm import Arm
from ftarm.cell.constraints import ActiveConstraints, Constraints, resolve
from ftarm.defaults import (  # noqa: F401  (re-exported by ftarm.workmap)
    DEFAULT_CELL_SIZE,
    DEFAULT_MAX_CELLS,
    DEFAULT_POLISH_CELLS,
    DEFAULT_TOLERANCE,
    MAP_OBJECTIVES,
)
from ftarm.workmap.grid import Grid

#: Best samples kept per cell (seeds of the refinement).
KEEP = 3

#: The default sample count aims at this many samples landing in each cell of the region.
SAMPLES_PER_CELL = 48

#: Default sample counts are kept between these.
MIN_SAMPLES = 1 << 16
MAX_SAMPLES = 1 << 23

#: Poses of the pilot run that finds the default region and the share landing in a region.
PILOT = 1 << 16

#: Sobol points per sampling chunk, and cells per refinement chunk.
SAMPLE_CHUNK = 1 << 16
CELL_CHUNK = 32

#: The refinement keeps the tip this far [m] inside the cube (and the angle this far [rad]
#: inside its tolerance), so rounding never puts it outside.
BOX_SLACK = 1e-6

#: A neighbour's refined pose restarts a cell in the second pass when it ended better by this
#: share of its value.
RESTART_GAIN = 1e-3

#: Restart passes at most (each around the cells the last one improved).
RESTART_PASSES = 3

OBJECTIVES = MAP_OBJECTIVES  # the objectives a map ranks by, from the one table


@dataclass(frozen=True)
class MapSetup:
    """What every chunk of a map shares (sent once to each worker).

    Attributes:
        arm: The arm, or its portable form for another process.
        constraints: The constraints, with the cell and the SRDF resolved on the client.
        grid: The cells.
        objective: ``"worst-case"`` or ``"index"``.
        failures: Joints locked at once.
        max_subsets: Cap on ``C(n, failures)``.
        rotation: Held tool orientation ``(3, 3)``, or ``None`` (free).
        tolerance: Largest angle from ``rotation`` [rad].
        seed: Seed of the Sobol scrambling.
        margins: Each joint's limit margin, resolved on the client [rad or m].
    """

    arm: Any
    constraints: Constraints
    grid: Grid
    objective: str
    failures: int
    max_subsets: int
    rotation: NDArray[np.float64] | None
    tolerance: float
    seed: int
    margins: NDArray[np.float64] | None = None


_ACTIVE: dict[int, tuple[MapSetup, Arm, ActiveConstraints]] = {}


def _prepared(setup: MapSetup) -> tuple[Arm, ActiveConstraints]:
    """The arm and its resolved constraints in this process, built once per setup (the cache
    holds the setup itself, so its ``id`` cannot be reused while it is there)."""
    hit = _ACTIVE.get(id(setup))
    if hit is None:
        from ftarm.arm.portable import as_arm

        arm = as_arm(setup.arm)
        _ACTIVE.clear()
        hit = (setup, arm, _constraints_here(arm, setup))
        _ACTIVE[id(setup)] = hit
    return hit[1], hit[2]


def _constraints_here(arm: Arm, setup: MapSetup) -> ActiveConstraints:
    """The constraints in this process. Without collisions only the client's narrowed bounds
    are needed (no collision model: a worker may lack the meshes); with them, the collision
    model is built here from the arm's URDF text."""
    options = setup.constraints
    if options.collisions or setup.margins is None:
        return resolve(arm, options)
    margins = np.asarray(setup.margins, dtype=float)
    return ActiveConstraints(
        options=options,
        margins=margins,
        lower=arm.kin.lower + margins,
        upper=arm.kin.upper - margins,
        model=None,
        clearance=None,
    )


def map_objective(setup: MapSetup, arm: Arm) -> Any:
    """The :class:`ftarm.search.objectives.Objective` a map ranks by, for its arm (the
    velocity limits and inertias are the arm's)."""
    from ftarm.search.objectives import get_objective

    return get_objective(setup.objective, setup.failures, arm)
