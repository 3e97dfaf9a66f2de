"""Files: outputs written atomically and never over another file unless asked; inputs read safely.

Every file ftarm writes goes through :func:`atomic_open`: the content goes to a temporary file
in the destination folder, is flushed to disk, then *published* under its name. Without
``force`` publishing is a hard link, which fails if the name exists, so a file that appeared
meanwhile (another run writing the same output) is never replaced; with ``force`` it is a
rename over a regular file, never over a device, a folder or a link. An interrupted run leaves
the old file or none, never half of one.

Inside :func:`output_batch` (the command line runs every command in one) the files of a run
are one outcome: if the run fails or is stopped, the files it published are removed again and
none it would replace is replaced. :func:`prepare_folder` then only plans its folder: folders
are created when the first file is written into them, and removed again if the run fails. So
a refused or interrupted run leaves no file and no folder.

:func:`read_input` reads a file the user named (a URDF, a trajectory) with a size cap, and
refuses folders and devices before reading them.
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import json
import os
import stat
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from ftarm.exceptions import InvalidInputError, OutputError, OutputExistsError

#: Errors of writing a file's content that the user can act on (space, quota, size, device).
_WRITE_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EROFS)

#: Errors of ``os.link`` on file systems without hard links; publishing then falls back to an
#: exclusive creation followed by a rename.
_NO_LINKS = (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.ENOSYS, errno.EXDEV, errno.EMLINK)

#: Characters of the destination's name kept in a temporary file's name.
_TEMP_NAME = 40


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
    import numpy as np  # not at import: the command line's --help loads nothing heavy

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


# --------------------------------------------------------------------------------------------
# Batches: the files of one run, published together
# --------------------------------------------------------------------------------------------


@dataclass
class _Staged:
    temp: Path
    dest: Path


@dataclass
class _Batch:
    planned: set[Path] = field(default_factory=set)
    created: list[Path] = field(default_factory=list)
    published: list[tuple[Path, int, int]] = field(default_factory=list)  # dest, device, inode
    replacing: list[_Staged] = field(default_factory=list)


_BATCH: contextvars.ContextVar[_Batch | None] = contextvars.ContextVar("ftarm_batch", default=None)


@contextlib.contextmanager
def output_batch() -> Iterator[None]:
    """Make the files written inside one outcome: all of them, or none.

    A new file is published as soon as it is written (so a name another run took meanwhile is
    refused at once, before anything is printed about it); a file that replaces another
    (``force``) waits for the end of the block. On an error (or an interrupt) the new files
    are removed again, no file is replaced, temporary files are removed, and so are the
    folders the block created.
    """
    batch = _Batch()
    token = _BATCH.set(batch)
    try:
        yield
        for item in batch.replacing:  # every replacement must be possible before any is made
            _check_replaceable(item.dest)
        while batch.replacing:
            item = batch.replacing[0]
            os.replace(item.temp, item.dest)
            batch.replacing.pop(0)
    except BaseException:
        for item in batch.replacing:
            with contextlib.suppress(OSError):
                item.temp.unlink()
        for dest, device, inode in batch.published:
            with contextlib.suppress(OSError):
                info = os.lstat(dest)
                if (info.st_dev, info.st_ino) == (device, inode):  # still ours
                    dest.unlink()
        for folder in reversed(batch.created):
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if empty: never a file the run did not write
        raise
    finally:
        _BATCH.reset(token)


def _abs(path: Path) -> Path:
    return Path(os.path.abspath(path))


# --------------------------------------------------------------------------------------------
# Checks before any work
# --------------------------------------------------------------------------------------------


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _check_name(dest: Path, folder: Path) -> None:
    limit = _name_max(folder)
    size = len(os.fsencode(dest.name))
    if size > limit:
        raise OutputError(
            f"cannot write {dest}: its name is {size} bytes long, over the {limit} the file "
            "system allows; choose a shorter name"
        )


def _check_replaceable(dest: Path) -> None:
    """Refuse to replace anything but a regular file (a device, a folder, a link, a FIFO)."""
    try:
        info = os.lstat(dest)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OutputError(f"cannot write {dest}: {exc.strerror}") from None
    if stat.S_ISREG(info.st_mode):
        return
    if stat.S_ISDIR(info.st_mode):
        raise OutputError(f"{dest} is a folder, where ftarm writes a file; choose another output")
    kind = "a symbolic link" if stat.S_ISLNK(info.st_mode) else "a device, FIFO or socket"
    raise OutputError(
        f"{dest} is {kind}, not a regular file; ftarm never replaces one (not even with "
        "`force`): choose another output",
        parameter="force",
    )


def check_writable(path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Check that ``path`` can be written, before any work is done.

    Args:
        path: The destination file.
        force: Allow replacing an existing regular file.

    Returns:
        The destination as a :class:`Path`.

    Raises:
        OutputError: if the file exists (and ``force`` is false) or is not a regular file, is a
            folder, its name is too long, or its folder does not exist (and is not planned by
            :func:`prepare_folder` in this batch) or is not writable.
    """
    dest = Path(path)
    folder = dest.parent if str(dest.parent) else Path(".")
    batch = _BATCH.get()
    planned = batch is not None and _abs(folder) in batch.planned
    _check_name(dest, folder)  # before lstat, which fails on such a name
    try:
        info: os.stat_result | None = os.lstat(dest)
    except FileNotFoundError:
        info = None
    except NotADirectoryError:
        info = None  # its folder is a file: said below
    except OSError as exc:
        raise OutputError(f"cannot write {dest}: {exc.strerror}") from None
    if info is not None:
        _check_replaceable(dest)  # a folder, a link, a device: never replaced, even with force
        if not force:
            raise OutputExistsError(str(dest))
    if planned and not folder.exists():
        return dest
    if not folder.is_dir():
        raise OutputError(f"the folder {folder} does not exist; create it first")
    if not os.access(folder, os.W_OK):
        raise OutputError(f"the folder {folder} is not writable; choose another output")
    return dest


def prepare_folder(path: str | os.PathLike[str]) -> Path:
    """An output folder: checked now, created when needed.

    Inside :func:`output_batch` a missing folder is only planned: it is created when the
    first file is written into it (and removed if the run fails), so a refused run creates no
    folder. Outside a batch it is created at once.

    Returns:
        The folder.

    Raises:
        OutputError: if it could not be created (a file in the way, a name too long, no
            permission) or is not writable.
    """
    folder = Path(path)
    missing: list[Path] = []
    probe = folder
    while True:
        try:
            info = os.stat(probe)
        except FileNotFoundError:
            missing.append(probe)
            if probe.parent == probe:
                break
            probe = probe.parent
            continue
        except OSError as exc:
            raise OutputError(f"cannot create the output folder {folder}: {exc.strerror}") from None
        if not stat.S_ISDIR(info.st_mode):
            raise OutputError(f"cannot create the output folder {folder}: Not a directory")
        break
    if missing:
        for part in missing:
            _check_name(part, probe)
        if not os.access(probe, os.W_OK):
            raise OutputError(f"cannot create the output folder {folder}: Permission denied")
        batch = _BATCH.get()
        if batch is not None:
            batch.planned.update(_abs(p) for p in missing)
            return folder
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the output folder {folder}: {exc.strerror}") from None
    elif not os.access(folder, os.W_OK):
        raise OutputError(f"the output folder {folder} is not writable; choose another one")
    return folder


def output_paths(
    folder: str | os.PathLike[str], names: dict[str, str], *, force: bool = False
) -> dict[str, Path]:
    """The files a run will write in ``folder``, each checked before any work.

    Args:
        folder: The output folder (see :func:`prepare_folder`).
        names: File names by key, e.g. ``{"csv": "panda_reach.csv"}``.
        force: Whether existing regular files may be replaced.

    Returns:
        The checked paths, by the same keys.

    Raises:
        OutputExistsError, InvalidInputError: as :func:`check_writable` and
            :func:`prepare_folder`.
    """
    base = prepare_folder(folder)
    return {key: check_writable(base / name, force=force) for key, name in names.items()}


def _make_planned(folder: Path) -> None:
    """Create a folder planned by :func:`prepare_folder` (and its planned parents)."""
    batch = _BATCH.get()
    if batch is None or folder.exists():
        return
    for part in reversed([folder, *folder.parents]):
        if not part.exists() and _abs(part) in batch.planned:
            try:
                part.mkdir()
            except FileExistsError:
                continue
            except OSError as exc:
                raise OutputError(
                    f"cannot create the output folder {part}: {exc.strerror}"
                ) from None
            batch.created.append(part)


# --------------------------------------------------------------------------------------------
# Writing and publishing
# --------------------------------------------------------------------------------------------


def _publish(temp: Path, dest: Path, force: bool) -> None:
    """Give the finished temporary file its name (see the module docstring)."""
    if force:
        _check_replaceable(dest)
        os.replace(temp, dest)
        return
    try:
        os.link(temp, dest)
    except FileExistsError:
        raise OutputExistsError(str(dest)) from None
    except OSError as exc:
        if exc.errno not in _NO_LINKS:
            raise OutputError(f"cannot write {dest}: {exc.strerror}") from None
        try:  # no hard links here: reserve the name, then rename over the reservation
            os.close(os.open(dest, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        except FileExistsError:
            raise OutputExistsError(str(dest)) from None
        os.replace(temp, dest)
        return
    temp.unlink()


def _write_error(dest: Path, exc: OSError) -> OutputError:
    hint = (
        "; free some space or choose another output"
        if exc.errno in (errno.ENOSPC, errno.EDQUOT)
        else ""
    )
    return OutputError(f"cannot write {dest}: {exc.strerror or exc}{hint}")


@contextlib.contextmanager
def atomic_open(
    path: str | os.PathLike[str], mode: str = "w", *, force: bool = True
) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on success publish it as ``path``.

    Inside :func:`output_batch` a replacement (``force``) waits for the end of the batch.

    Args:
        path: The destination.
        mode: ``"w"`` (text, UTF-8) or ``"wb"``.
        force: Replace an existing regular file.

    Yields:
        The open temporary file.

    Raises:
        OutputError: if the destination cannot be written, the disk is full, or the
            destination appeared meanwhile (without ``force``).
    """
    dest = check_writable(path, force=force)
    folder = dest.parent if str(dest.parent) else Path(".")
    _make_planned(folder)
    try:
        fd, name = tempfile.mkstemp(
            prefix=f".{dest.name[:_TEMP_NAME]}.", suffix=".part", dir=folder
        )
    except OSError as exc:
        raise OutputError(f"cannot write {dest}: {exc.strerror}") from None
    temp = Path(name)
    try:
        handle: IO[Any] = os.fdopen(fd, mode, encoding=None if "b" in mode else "utf-8")
        with handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        # mkstemp makes the file private (0600); give it the usual permissions of new files.
        os.chmod(temp, 0o666 & ~_umask())
        batch = _BATCH.get()
        if batch is not None and force and os.path.lexists(dest):
            _check_replaceable(dest)
            batch.replacing.append(_Staged(temp, dest))
        else:  # a new file is published at once (and readable by the rest of the run)
            info = os.stat(temp)
            _publish(temp, dest, force and batch is None)
            if batch is not None:
                batch.published.append((dest, info.st_dev, info.st_ino))
    except BaseException as exc:
        with contextlib.suppress(OSError):
            temp.unlink()
        if isinstance(exc, OSError) and exc.errno in _WRITE_ERRORS:
            raise _write_error(dest, exc) from None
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


# --------------------------------------------------------------------------------------------
# Reading the files a user names
# --------------------------------------------------------------------------------------------


def human_size(count: float) -> str:
    """A number of bytes as a short text (``"5.0 GiB"``)."""
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if count >= scale:
            return f"{count / scale:.1f} {unit}"
    return f"{count:.0f} bytes"


def read_input(
    path: str | os.PathLike[str],
    what: str,
    *,
    max_bytes: int,
    error: type[Exception] = InvalidInputError,
) -> bytes:
    """The bytes of a file the user named, read with every check a user error deserves.

    A folder or a device (``/dev/zero``) is refused before it is read; a regular file over
    ``max_bytes`` (a huge or sparse file) before it is read; a pipe is read up to
    ``max_bytes`` and refused beyond. So nothing here hangs on an endless input or allocates
    what the file claims.

    Args:
        path: The file.
        what: What it should be, for messages (``"URDF"``, ``"trajectory"``).
        max_bytes: The largest content accepted [bytes].
        error: The error class to raise (an :class:`InvalidInputError` subclass).

    Raises:
        error: for a missing, unreadable or oversized file, a folder or a device.
    """
    file = Path(path)
    what = what.removesuffix(" file")  # "targets file" reads "targets file FILE", not "file file"
    try:
        info = os.stat(file)
    except FileNotFoundError:
        raise error(f"{what} file {file} does not exist; check the path") from None
    except OSError as exc:
        raise error(f"cannot read {what} file {file}: {exc.strerror}") from None
    if stat.S_ISDIR(info.st_mode):
        raise error(f"{file} is a folder; give the {what} file")
    if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode):
        raise error(f"{file} is a device, not a file; give the {what} file")
    cap = human_size(max_bytes)
    too_big = (
        f"{what} file {file} is over the {cap} ftarm reads"
        if not stat.S_ISREG(info.st_mode)
        else f"{what} file {file} is {human_size(info.st_size)}, over the {cap} ftarm reads"
    )
    if stat.S_ISREG(info.st_mode) and info.st_size > max_bytes:
        raise error(f"{too_big}; is it the right file?")
    try:
        fd = os.open(file, os.O_RDONLY)
        with os.fdopen(fd, "rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise error(f"cannot read {what} file {file}: {exc.strerror}") from None
    if len(data) > max_bytes:
        raise error(f"{too_big}; is it the right file?")
    return data
