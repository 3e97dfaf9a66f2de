"""The one exception hierarchy of ftarm.

Every error raised on purpose by ftarm derives from :class:`FtarmError`. Each message names the
problem and the way out, with the valid choices where there are some. The command line turns
:class:`FtarmError` into ``ftarm: error: ...`` on one line and exit status 2 (input errors) or
1 (anything else, see :attr:`FtarmError.exit_status`).
"""

from __future__ import annotations

import contextlib
import difflib
import math
from collections.abc import Iterable, Iterator


def suggest(name: str, choices: Iterable[str], *, limit: int = 8) -> str:
    """Return a short ``did you mean`` / ``valid choices`` clause for an error message.

    Args:
        name: The name the caller asked for.
        choices: The valid names.
        limit: How many valid names to list at most.

    Returns:
        A clause such as ``"did you mean 'panda_link8'? (valid: a, b, c)"``.
    """
    choices = sorted(set(choices))
    close = difflib.get_close_matches(name, choices, n=3, cutoff=0.5)
    shown = ", ".join(choices[:limit]) + (", ..." if len(choices) > limit else "")
    if close:
        return f"did you mean {' or '.join(repr(c) for c in close)}? (valid: {shown})"
    return f"valid choices: {shown}" if choices else "there are no valid choices"


class FtarmError(Exception):
    """Base class of every error ftarm raises on purpose.

    Messages speak of the library's own parameters, written in backquotes (`` `effort` ``,
    `` `samples` ``), never of command-line flags: the command line replaces the backquoted
    :attr:`parameter` by its flag and maps the error class to its exit status and hint.

    Args:
        message: What is wrong and the way out.
        parameter: The name of the function parameter at fault, if any.
    """

    #: Exit status the command line uses for this error: 2 for input errors, 1 otherwise.
    exit_status: int = 2

    #: The function parameter at fault (``None`` when the error is about no one parameter).
    parameter: str | None = None

    #: Other parameters the message names as ways out (the command line names their flags).
    related_parameters: tuple[str, ...] = ()

    def __init__(self, message: str = "", *, parameter: str | None = None) -> None:
        super().__init__(message)
        if parameter is not None:
            self.parameter = parameter


class InvalidInputError(FtarmError, ValueError):
    """An argument has the wrong shape, type or value (NaN, out of range, ...)."""


class TooManySubsetsError(InvalidInputError):
    """Locking k joints at once would need more subsets than the caller allowed."""


class SizeLimitError(InvalidInputError):
    """A size is over the cap ftarm puts on it, so that a run never asks for what cannot be
    allocated; the message says how to raise the cap.

    Attributes:
        parameter: The library argument that holds the cap (``"max_samples"``, ...).
        value: The size asked for.
        limit: The cap.
    """

    def __init__(self, message: str, *, parameter: str, value: float, limit: float) -> None:
        super().__init__(message, parameter=parameter)
        self.value = value
        self.limit = limit


class OutOfMemoryError(FtarmError, MemoryError):
    """An allocation whose size ftarm knows failed: the message names what was large, how
    large, and the parameter that makes it smaller (:func:`allocating` raises it).

    Attributes:
        nbytes: The size of the allocation [bytes].
    """

    def __init__(
        self,
        message: str,
        *,
        nbytes: float,
        parameter: str | None = None,
        related: tuple[str, ...] = (),
    ) -> None:
        super().__init__(message, parameter=parameter)
        self.nbytes = nbytes
        self.related_parameters = related


def format_bytes(nbytes: float) -> str:
    """``nbytes`` in the largest decimal unit below it, three digits: ``"180 GB"``."""
    units = ("bytes", "kB", "MB", "GB", "TB", "PB", "EB")
    value, unit = float(nbytes), 0
    while value >= 1000 and unit < len(units) - 1:
        value, unit = value / 1000, unit + 1
    return f"{value:.3g} {units[unit]}"


@contextlib.contextmanager
def allocating(
    what: str,
    nbytes: float,
    way_out: str,
    *,
    parameter: str | None = None,
    related: tuple[str, ...] = (),
) -> Iterator[None]:
    """Turn a ``MemoryError`` of the block into :class:`OutOfMemoryError`, whose one line says
    ``not enough memory for WHAT (about NBYTES); WAY_OUT``.

    Args:
        what: The quantity allocated, with its sizes (``"the map's 4e+09 cells x 7 joints"``).
        nbytes: What it takes [bytes].
        way_out: The parameter to lower, in backquotes (``"use fewer `samples`"``).
        parameter: The parameter ``way_out`` names first.
        related: Other parameters it names.
    """
    try:
        yield
    except MemoryError as exc:
        if isinstance(exc, OutOfMemoryError):
            raise
        raise OutOfMemoryError(
            f"not enough memory for {what} (about {format_bytes(nbytes)}); {way_out}",
            nbytes=nbytes,
            parameter=parameter,
            related=related,
        ) from exc


class NotOrthogonalError(InvalidInputError):
    """A matrix that must be orthogonal is not."""


class ConvergenceError(FtarmError):
    """An iterative method stopped before reaching its tolerance."""

    exit_status = 1


class RobotNotFoundError(InvalidInputError):
    """A robot name is neither in the registry nor a path to a URDF file."""


class ModelError(InvalidInputError):
    """A robot description cannot be loaded or does not describe an arm ftarm can use."""


class PackageNotFoundError(ModelError):
    """A ``package://NAME`` or ``$(find NAME)`` names a ROS package that no folder holds; the
    message names the ``packages`` entry to add."""

    related_parameters = ("package_dirs",)


class FrameNotFoundError(ModelError):
    """A frame name does not exist in the model."""


class JointNotFoundError(ModelError):
    """A joint name does not exist in the model, or is not on the chain to the tip."""


class OutputError(FtarmError):
    """An output file cannot be written (exists, or its folder is not writable)."""


class OutputExistsError(OutputError):
    """An output file exists and the caller did not ask to replace it.

    Attributes:
        path: The file.
    """

    def __init__(self, path: str) -> None:
        super().__init__(f"{path} exists; pass `force` to replace it", parameter="force")
        self.path = path


class OutsideLimitsError(InvalidInputError):
    """A joint value is outside the joint's limits.

    Attributes:
        joint: The joint's name.
        index: Its position in the configuration.
        value: The value [rad or m].
        lower: The lower limit [rad or m].
        upper: The upper limit [rad or m].
    """

    def __init__(
        self, joint: str, index: int, value: float, lower: float, upper: float, unit: str = "rad"
    ) -> None:
        degrees = (
            "; is it in degrees? ftarm takes radians (degrees x pi/180)"
            if unit == "rad" and abs(value) > 2 * math.pi
            else ""
        )
        super().__init__(
            f"q[{index}] ({joint}) = {value:.6g} {unit} is outside its limits "
            f"[{lower:.6g}, {upper:.6g}]; move it inside{degrees}",
            parameter="q",
        )
        self.joint = joint
        self.index = index
        self.value = value
        self.lower = lower
        self.upper = upper


class CellError(InvalidInputError):
    """A cell (scene) description is wrong: unknown keys, bad values, an unreadable mesh.

    Attributes:
        source: Where the cell came from (a file path or a registry entry).
        obstacle: The obstacle's name or number, or ``None`` for the file as a whole.
    """

    def __init__(self, message: str, *, source: str = "", obstacle: str | None = None) -> None:
        super().__init__(message)
        self.source = source
        self.obstacle = obstacle


class CollisionModelError(ModelError):
    """The collision model cannot be built: an SRDF naming unknown links, no geometry, ...

    Attributes:
        source: The file at fault (an SRDF or a URDF), or ``""``.
        names: The names at fault (e.g. unknown links).
    """

    def __init__(self, message: str, *, source: str = "", names: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.source = source
        self.names = names


class NoFeasiblePoseError(InvalidInputError):
    """No sampled pose satisfies the clearance and joint-limit constraints.

    Attributes:
        tried: How many poses were tested.
        clearance: The clearance asked for [m].
    """

    def __init__(
        self, message: str, *, tried: int, clearance: float, parameter: str | None = None
    ) -> None:
        super().__init__(message, parameter=parameter)
        self.tried = tried
        self.clearance = clearance


class LockRangeError(InvalidInputError):
    """A joint's lock range is not a range of angles within its limits.

    Attributes:
        joint: The joint's name.
        lower, upper: The range asked for [rad or m].
        limits: The joint's limits ``(lower, upper)`` [rad or m].

    A revolute joint's range beyond 2 pi gets the hint that it may be in degrees.
    """

    def __init__(
        self,
        joint: str,
        lower: float,
        upper: float,
        limit_lower: float,
        limit_upper: float,
        problem: str,
        unit: str = "rad",
    ) -> None:
        degrees = (
            "; is it in degrees? ftarm takes radians (degrees x pi/180)"
            if unit == "rad" and max(abs(lower), abs(upper)) > 2 * math.pi
            else ""
        )
        super().__init__(
            f"the lock range {lower:g}:{upper:g} of {joint} {problem}; give LO:HI with LO <= HI "
            f"within its limits [{limit_lower:.6g}, {limit_upper:.6g}]{degrees}"
        )
        self.joint = joint
        self.lower = lower
        self.upper = upper
        self.limits = (limit_lower, limit_upper)


class LimitMarginError(InvalidInputError):
    """A limit margin leaves no room for a joint.

    Attributes:
        joint: The joint's name.
        margin: The margin asked for [rad or m].
        half_range: Half of the joint's range [rad or m].
    """

    def __init__(self, message: str, *, joint: str, margin: float, half_range: float) -> None:
        super().__init__(message)
        self.joint = joint
        self.margin = margin
        self.half_range = half_range


class PathNotFollowedError(InvalidInputError):
    """The healthy arm cannot follow a tip path from its start.

    Attributes:
        waypoint: The first waypoint it cannot reach (0: the path's first point).
        waypoints: The path's number of waypoints.
        time: That waypoint's time [s].
        target: That waypoint's goal [m, rad].
        error: How far the tip stays from it [m].
    """

    def __init__(
        self,
        *,
        waypoint: int,
        waypoints: int,
        time: float,
        target: tuple[float, ...],
        error: float,
    ) -> None:
        where = "its first point" if waypoint == 0 else f"waypoint {waypoint + 1} of {waypoints}"
        goal = ", ".join(f"{v:.4g}" for v in target)
        away = (
            f"its tip stays {1000 * error:.3g} mm away"
            if math.isfinite(1000 * error)
            else "it is out of any reach"
        )
        super().__init__(
            f"the healthy arm cannot follow the path: at {where} (t = {time:g} s, target "
            f"[{goal}]) {away}; make the path smaller, move it within reach, or start elsewhere"
        )
        self.waypoint = waypoint
        self.waypoints = waypoints
        self.time = time
        self.target = target
        self.error = error


class ExecutorError(FtarmError):
    """A sweep could not run where it was sent: the distributed extra is missing, the scheduler
    cannot be reached, or the cluster lost the work."""

    exit_status = 1


class ChunkError(ExecutorError):
    """One chunk of a sweep raised; the error names the chunk and carries the original.

    Attributes:
        chunk: Index of the chunk in the sweep's plan.
        what: What the chunk covers (for example ``"poses 16384-32767"``).
    """

    def __init__(self, chunk: int, what: str, cause: BaseException) -> None:
        detail = " ".join(str(cause).split()) or "no message"
        super().__init__(f"chunk {chunk} ({what}) failed: {type(cause).__name__}: {detail}")
        self.chunk = chunk
        self.what = what
        if isinstance(cause, FtarmError):
            self.exit_status = cause.exit_status


class TooManyCellsError(InvalidInputError):
    """The region holds more cells than the cap.

    Attributes:
        cells: Cells of the region.
        cap: The cap.
    """

    def __init__(self, message: str, *, cells: int, cap: int) -> None:
        super().__init__(message)
        self.cells = cells
        self.cap = cap
