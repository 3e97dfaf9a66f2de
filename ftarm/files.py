"""Writing output files: atomically, never over an existing file unless asked, and as JSON.

Every file ftarm writes goes through :func:`atomic_write`: the content goes to a temporary file
in the destination folder, is flushed to disk, then renamed over the destination. An
interrupted run leaves the old file or none, never half of one.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from ftarm.exceptions import OutputError, OutputExistsError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars and arrays (also nested in dicts, lists, tuples) to plain Python."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, Path):
        return str(value)
    return value


def dumps(value: Any) -> str:
    """Serialise to JSON text (numpy-aware, NaN refused so the output is strict JSON)."""
    return json.dumps(to_jsonable(value), indent=2, allow_nan=False)


def check_writable(path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Check that ``path`` can be written, before any work is done.

    Args:
        path: The destination file.
        force: Allow replacing an existing file.

    Returns:
        The destination as a :class:`Path`.

    Raises:
        OutputError: if the file exists (and ``force`` is false), is a folder, or its folder
            does not exist or is not writable.
    """
    dest = Path(path)
    if dest.is_dir():
        raise OutputError(f"{dest} is a folder; give a file name")
    if dest.exists() and not force:
        raise OutputExistsError(str(dest))
    folder = dest.parent if str(dest.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"the folder {folder} does not exist; create it first")
    if not os.access(folder, os.W_OK):
        raise OutputError(f"the folder {folder} is not writable; choose another output")
    return dest


def prepare_folder(path: str | os.PathLike[str]) -> Path:
    """Create an output folder (and parents) if needed and check it is writable.

    Raises:
        OutputError: if it cannot be created or written.
    """
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the output folder {folder}: {exc.strerror}") from None
    if not os.access(folder, os.W_OK):
        raise OutputError(f"the output folder {folder} is not writable; choose another one")
    return folder


@contextlib.contextmanager
def atomic_open(
    path: str | os.PathLike[str], mode: str = "w", *, force: bool = True
) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on success rename it to ``path``.

    Args:
        path: The destination.
        mode: ``"w"`` (text, UTF-8) or ``"wb"``.
        force: Replace an existing destination.

    Yields:
        The open temporary file.

    Raises:
        OutputError: if the destination cannot be written.
    """
    dest = check_writable(path, force=force)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".part", dir=dest.parent or ".")
    try:
        handle: IO[Any] = os.fdopen(fd, mode, encoding=None if "b" in mode else "utf-8")
        with handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        # mkstemp makes the file private (0600); give it the usual permissions of new files.
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write(path: str | os.PathLike[str], content: str | bytes, *, force: bool = True) -> Path:
    """Write ``content`` to ``path`` atomically.

    Args:
        path: The destination.
        content: Text (written as UTF-8) or bytes.
        force: Replace an existing destination.

    Returns:
        The destination path.
    """
    mode = "wb" if isinstance(content, bytes) else "w"
    with atomic_open(path, mode, force=force) as handle:
        handle.write(content)
    return Path(path)


def atomic_save(
    path: str | os.PathLike[str],
    writer: Callable[[IO[Any]], None],
    *,
    binary: bool = False,
    force: bool = True,
) -> Path:
    """Let ``writer`` fill a temporary file, then move it to ``path`` (e.g. ``fig.savefig``).

    Args:
        path: The destination.
        writer: Called with the open temporary file.
        binary: Open in binary mode.
        force: Replace an existing destination.

    Returns:
        The destination path.
    """
    with atomic_open(path, "wb" if binary else "w", force=force) as handle:
        writer(handle)
    return Path(path)
