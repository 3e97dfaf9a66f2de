"""Stop signals for a command-line run: SIGTERM and SIGHUP raise :class:`Terminated` (SIGINT
stays ``KeyboardInterrupt``), and a stop that some code swallowed still stops the run.

Python's default for SIGTERM and SIGHUP ends the process at once, with no ``finally``: a
half-written temporary file stays and a live meshcat server is orphaned. So the run turns
them into an exception. An exception raised by a signal handler can be lost, though: the
handler runs at whatever bytecode the main thread is at, and code below ftarm (a library's
``except BaseException`` that carries on, a C extension that checks for signals and drops
the error) may eat it. Seen on Python 3.10: a workspace audit that got SIGTERM while writing
its CSV finished and exited 0, about one run in twelve. So the handler also records the
signal; :func:`raise_if_stopped` raises it again, and the command line calls it at every
progress update and before a run's files are published.

A signal that lands inside a compiled (numba) call comes out of it as ``SystemError: ...
returned a result with an exception set``, whose cause is the stop; :func:`stop_behind` finds
the stop behind such an error (or recorded while it was raised), so the run reports the stop,
not a failed chunk. The handlers stay until the process exits (``keep=True``): a stop that
lands after the run's files are published is recorded and ignored, never the default action
that would kill the process between publishing and exiting.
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

#: The stop signals of the last run once it ended (and any received after it), for the error
#: handler that runs after the run (:func:`stop_behind`).
_LAST: list[int] = []


def _stop(signum: int) -> BaseException:
    return KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)


def _terminate(signum: int, frame: object) -> None:
    _RECEIVED.append(signum)
    raise _stop(signum)


def _late(signum: int, frame: object) -> None:
    """After the run: the files are published and the process is exiting; record only."""
    _LAST.append(signum)


def stop_behind(exc: BaseException) -> BaseException | None:
    """The stop behind an error: a ``KeyboardInterrupt`` or :class:`Terminated` in its chain of
    causes (a signal inside a numba call surfaces as ``SystemError``), else the first stop
    signal recorded during the run, else ``None``."""
    seen: set[int] = set()
    link: BaseException | None = exc
    while link is not None and id(link) not in seen:
        if isinstance(link, (KeyboardInterrupt, Terminated)):
            return link
        seen.add(id(link))
        link = link.__cause__ or link.__context__
    recorded = _RECEIVED or _LAST
    return _stop(recorded[0]) if recorded else None


def raise_if_stopped() -> None:
    """Raise the first stop signal of the run again, if one arrived.

    Raises:
        KeyboardInterrupt: if SIGINT (Ctrl-C) came first.
        Terminated: if SIGTERM or SIGHUP came first.
    """
    if _RECEIVED:
        raise _stop(_RECEIVED[0])


@contextlib.contextmanager
def stopping_signals(*, keep: bool = False) -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into :class:`Terminated` for the run, and record them and
    SIGINT (main thread only).

    A signal the caller set to be ignored (``nohup``) or handled its own way stays so. The
    signals recorded stay readable by :func:`stop_behind` until the next run.

    Args:
        keep: Leave a recording handler in place after the run instead of the previous ones
            (the process is about to exit: a late stop must not kill it with the default
            action once its files are published).
    """
    names = [n for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n)]
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _RECEIVED.clear()
    _LAST.clear()
    previous = {}
    for name in names:
        signum = getattr(signal, name)
        default = signal.default_int_handler if signum == signal.SIGINT else signal.SIG_DFL
        if signal.getsignal(signum) is default:
            previous[signum] = signal.signal(signum, _terminate)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, _late if keep else handler)
        _LAST[:] = _RECEIVED
        _RECEIVED.clear()
