"""The library's default values and choice lists, in one module that imports nothing heavy.

The library functions take their defaults from here, and the command line shows the same
values in ``--help`` without loading Pinocchio or numba.
"""

from __future__ import annotations

from typing import Literal

#: Objectives of the pose search: the quantity whose minimum over locked joints is maximised.
ObjectiveName = Literal[
    "worst-case",
    "index",
    "relative-manipulability",
    "velocity-capacity",
    "free-swinging",
    "slowed",
]

#: The objectives, in one table: each name, and whether a workspace map can rank by it (the
#: map records the worst case and the index of each cell beside the objective's value; the
#: relative manipulability is not offered there).
OBJECTIVE_ON_MAPS: dict[str, bool] = {
    "worst-case": True,
    "index": True,
    "relative-manipulability": False,
    "velocity-capacity": True,
    "free-swinging": True,
    "slowed": True,
}

#: Every objective's name (the pose search's ``--objective`` choices).
OBJECTIVES: tuple[str, ...] = tuple(OBJECTIVE_ON_MAPS)

#: The objectives of a map (``ftarm map --objective``).
MAP_OBJECTIVES: tuple[str, ...] = tuple(name for name, on in OBJECTIVE_ON_MAPS.items() if on)

#: Default effort of the pose search (unitless): ``32768 * effort`` global samples and
#: ``32 * effort`` local runs; an effort of 1 takes about a second on a quiet 2-core machine.
DEFAULT_EFFORT = 3.0

#: Default cap on the number of locked subsets ``C(n, k)`` evaluated per pose.
DEFAULT_MAX_SUBSETS = 10_000

#: Default cap on the poses of one workspace audit (it keeps 24 bytes of results per pose).
DEFAULT_MAX_SAMPLES = 100_000_000

#: Default cap on the joints of a Givens design (an n x n matrix, about n^3 work per sweep).
DEFAULT_MAX_JOINTS = 1000

#: Largest effort of the pose search (about a day of work).
MAX_EFFORT = 86_400.0

#: Default worst case (unitless) a workspace audit counts as acceptable.
DEFAULT_THRESHOLD = 0.1

#: Default clearance [m] between every tested pair of the arm and its cell.
DEFAULT_CLEARANCE = 0.01

#: What a result says about collisions when the arm has no collision geometry at all.
NOT_CHECKED = "not checked"

#: Where the default floor of an arm without a cell comes from (its ``Cell.source``).
DEFAULT_FLOOR_SOURCE = "default floor through the base (z = 0)"

#: Default limit margin: this share of each joint's range, capped at LIMIT_MARGIN_CAP [rad or m].
LIMIT_MARGIN_SHARE = 0.05
LIMIT_MARGIN_CAP = 0.1

#: Formats of per-pose result tables (:mod:`ftarm.io.tables`).
TableFormat = Literal["csv", "parquet"]

TABLE_FORMATS: tuple[str, ...] = ("csv", "parquet")

#: Default side of a workspace map's cells [m].
DEFAULT_CELL_SIZE = 0.05

#: Default cap on the number of cells of a map.
DEFAULT_MAX_CELLS = 250_000

#: Cells of a map the local search polishes after the climb (every cell of a smaller map).
DEFAULT_POLISH_CELLS = 512

#: Default tolerance [rad] on a held tool orientation (maps, reach).
DEFAULT_TOLERANCE = 0.1

#: Sobol starts of ``reach``'s inverse kinematics before a (target, joint, angle) is called
#: unreachable, besides the warm starts (an independent search overturned a verdict of 16).
DEFAULT_REACH_STARTS = 64
