"""ftarm: how well a robot arm survives a joint failure, and where it should stand to survive best.

The public API. The maths (:func:`fault_tolerance`, :func:`givens_design`) works on plain
arrays; the arm layer turns a robot and a pose into Jacobians. The meshcat viewer lives in
:mod:`ftarm.viewer` and is not imported here, so the maths loads without it.
"""

from ftarm.exceptions import (
    ConvergenceError,
    FtarmError,
    InvalidInputError,
    NotOrthogonalError,
    TooManySubsetsError,
)
from ftarm.measures import FaultTolerance, fault_tolerance, ideal_worst_case

__version__ = "0.1.0"

__all__ = [
    "ConvergenceError",
    "FaultTolerance",
    "FtarmError",
    "InvalidInputError",
    "NotOrthogonalError",
    "TooManySubsetsError",
    "__version__",
    "fault_tolerance",
    "ideal_worst_case",
]
