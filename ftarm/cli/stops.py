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


def _stop(signum: int) -> BaseException:
    return KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)


def _terminate(signum: int, frame: object) -> None:
    _RECEIVED.append(signum)
    raise _stop(signum)


def raise_if_stopped() -> None:
    """Raise the first stop signal of the run again, if one arrived.

    Raises:
        KeyboardInterrupt: if SIGINT (Ctrl-C) came first.
        Terminated: if SIGTERM or SIGHUP came first.
    """
    if _RECEIVED:
        raise _stop(_RECEIVED[0])


@contextlib.contextmanager
def stopping_signals() -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into :class:`Terminated` for the run, and record them and
    SIGINT (main thread only).

    A signal the caller set to be ignored (``nohup``) or handled its own way stays so.
    """
    names = [n for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n)]
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _RECEIVED.clear()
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
            signal.signal(signum, handler)
        _RECEIVED.clear()
