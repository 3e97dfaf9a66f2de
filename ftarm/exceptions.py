"""The one exception hierarchy of ftarm.

Every error raised on purpose by ftarm derives from :class:`FtarmError`. Each message names the
problem and the way out, with the valid choices where there are some. The command line turns
:class:`FtarmError` into ``ftarm: error: ...`` on one line and exit status 2 (input errors) or
1 (anything else, see :attr:`FtarmError.exit_status`).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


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
    """Base class of every error ftarm raises on purpose."""

    #: Exit status the command line uses for this error: 2 for input errors, 1 otherwise.
    exit_status: int = 2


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
        super().__init__(message)
        self.parameter = parameter
        self.value = value
        self.limit = limit


class NotOrthogonalError(InvalidInputError):
    """A matrix that must be orthogonal is not."""


class ConvergenceError(FtarmError):
    """An iterative method stopped before reaching its tolerance."""

    exit_status = 1


class RobotNotFoundError(InvalidInputError):
    """A robot name is neither in the registry nor a path to a URDF file."""


class ModelError(InvalidInputError):
    """A robot description cannot be loaded or does not describe an arm ftarm can use."""


class FrameNotFoundError(ModelError):
    """A frame name does not exist in the model."""


class JointNotFoundError(ModelError):
    """A joint name does not exist in the model, or is not on the chain to the tip."""


class OutputError(FtarmError):
    """An output file cannot be written (exists, or its folder is not writable)."""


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

    def __init__(self, message: str, *, tried: int, clearance: float) -> None:
        super().__init__(message)
        self.tried = tried
        self.clearance = clearance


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
