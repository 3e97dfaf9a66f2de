"""What compiled libraries print: captured at the file-descriptor level, told in one line.

Pinocchio's URDF parser (urdfdom), its MJCF parser and the mesh loader (assimp, through coal)
write their complaints straight to the process's file descriptors 1 and 2, several lines
each (``Error: joint 'j3' is not unique.`` then ``at line 231 in .../model.cpp``), beside the
exception they raise. Python's ``sys.stdout`` and ``sys.stderr`` never see those bytes, so
:func:`captured_output` points the two descriptors at a temporary file while a compiled call
runs (and back, whatever happens), and :func:`native_problem` turns what was caught into the
one line an error message needs.

The descriptors belong to the whole process: while a capture runs, anything any thread writes
to them is caught too. Captures are short (one parse) and serialised by a lock.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import sys
import tempfile
import threading
from collections.abc import Iterator
from dataclasses import dataclass

_LOCK = threading.Lock()

try:
    _LIBC: ctypes.CDLL | None = ctypes.CDLL(None)
except OSError:  # pragma: no cover - no C library to flush (not on Linux or macOS)
    _LIBC = None

#: Lines of urdfdom and assimp output that say where in *their* sources a message came from.
_WHERE = re.compile(r"^\s*(at line \d+ in |From file:|in function:|at line:|Hint:)", re.IGNORECASE)


@dataclass
class Captured:
    """What the compiled code printed while :func:`captured_output` ran (set on exit)."""

    text: str = ""


def _flush() -> None:
    """Flush Python's and C's buffered output, so that nothing crosses a redirection."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    if _LIBC is not None:
        with contextlib.suppress(Exception):
            _LIBC.fflush(None)


@contextlib.contextmanager
def captured_output() -> Iterator[Captured]:
    """Catch everything written to file descriptors 1 and 2 inside the block.

    Yields:
        A :class:`Captured` whose ``text`` holds the output once the block has ended (also
        when it ends with an exception).
    """
    captured = Captured()
    with _LOCK, tempfile.TemporaryFile() as sink:
        _flush()
        try:
            saved = [os.dup(1), os.dup(2)]
        except OSError:  # no descriptors to redirect (a daemon): nothing to capture
            yield captured
            return
        try:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            try:
                yield captured
            finally:
                _flush()
                os.dup2(saved[0], 1)
                os.dup2(saved[1], 2)
        finally:
            for fd in saved:
                os.close(fd)
            sink.seek(0)
            captured.text = sink.read().decode("utf-8", "replace")


def native_problem(text: str, fallback: str = "") -> str:
    """The first problem a compiled library reported, in one line.

    urdfdom writes ``Error:   <message>`` lines (the first one is the cause, the rest follow
    from it) and assimp a ``message: ...`` line; lines that only say where in the library's
    own sources a message came from are dropped.

    Args:
        text: What :func:`captured_output` caught (or an exception's text).
        fallback: What to say when nothing useful was caught.
    """
    lines = [" ".join(line.split()) for line in text.splitlines()]
    lines = [line for line in lines if line and not _WHERE.match(line)]
    for prefix in ("Error:", "message:"):
        for line in lines:
            if line.startswith(prefix):
                found = line.removeprefix(prefix).strip().rstrip(".")
                rest = lines[lines.index(line) + 1 :]
                if prefix == "message:" and rest:  # assimp: the reason is on the next line
                    found = f"{found}: {rest[0].rstrip('.')}"
                return found
    return lines[0].rstrip(".") if lines else fallback
