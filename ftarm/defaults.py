"""The library's default values and choice lists, in one module that imports nothing heavy.

The library functions take their defaults from here, and the command line shows the same
values in ``--help`` without loading Pinocchio or numba.
"""

from __future__ import annotations

from typing import Literal

#: Objectives of the pose search: the quantity whose minimum over locked joints is maximised.
ObjectiveName = Literal["worst-case", "index", "relative-manipulability"]

OBJECTIVES: tuple[str, ...] = ("worst-case", "index", "relative-manipulability")

#: Default nominal budget of the pose search [s].
DEFAULT_BUDGET = 3.0

#: Default cap on the number of locked subsets ``C(n, k)`` evaluated per pose.
DEFAULT_MAX_SUBSETS = 10_000

#: Default cap on the poses of one workspace audit (it keeps 24 bytes of results per pose).
DEFAULT_MAX_SAMPLES = 100_000_000

#: Default cap on the joints of a Givens design (an n x n matrix, about n^3 work per sweep).
DEFAULT_MAX_JOINTS = 1000

#: Largest nominal budget [s] of the pose search (a day of work).
MAX_BUDGET = 86_400.0

#: Default worst case (unitless) a workspace audit counts as acceptable.
DEFAULT_THRESHOLD = 0.1

#: Formats of per-pose result tables (:mod:`ftarm.tables`).
TableFormat = Literal["csv", "parquet"]

TABLE_FORMATS: tuple[str, ...] = ("csv", "parquet")
