"""Stop signals for a command-line run: SIGTERM and SIGHUP raise :class:`Terminated`, and a
stop that some code swallowed still stops the run.

Python's default for SIGTERM and SIGHUP ends the process at once, with no ``finally``: a
half-written temporary file stays and a live meshcat server is orphaned. So the run turns
them into an exception. An exception raised by a signal handler can be lost, though: the
handler runs at whatever bytecode the main thread is at, and code below ftarm (a library's
``except BaseException`` that carries on, a C extension that checks for signals and drops
the error) may eat it. Seen on Python 3.10: a workspace audit that got SIGTERM while writing
its CSV finished and exited 0, about one run in twelve. So the handler also records the
signal; :func:`raise_if_stopped` raises it again, and the command line calls it at every
progress update and before a run's files are published.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived; raised so that every cleanup runs (not an ``Exception``)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


#: The stop signals received during the run, in order.
_RECEIVED: list[int] = []


def _terminate(signum: int, frame: object) -> None:
    _RECEIVED.append(signum)
    raise Terminated(signum)


def raise_if_stopped() -> None:
    """Raise :class:`Terminated` for the first stop signal of the run, if one arrived.

    Raises:
        Terminated: if SIGTERM or SIGHUP arrived during the run.
    """
    if _RECEIVED:
        raise Terminated(_RECEIVED[0])


@contextlib.contextmanager
def stopping_signals() -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into :class:`Terminated` for the run (main thread only).

    A signal the caller set to be ignored (``nohup``) stays ignored.
    """
    names = [n for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n)]
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _RECEIVED.clear()
    previous = {}
    for name in names:
        signum = getattr(signal, name)
        if signal.getsignal(signum) is signal.SIG_DFL:
            previous[signum] = signal.signal(signum, _terminate)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        _RECEIVED.clear()
