"""Run small linear algebra on the calling thread only, and size the kernels' threads to the
cores that are actually free.

ftarm's pose search and nearest-design solver work on matrices of a few dozen rows, one at a
time. Waking a thread pool for each costs far more than the work, and on a loaded machine the
cost explodes: SLSQP on 41 variables takes 0.7 ms per iteration on one thread and 15 ms with
OpenBLAS's two threads contending with other processes (``scripts/bench/bench_optimize.py`` shows
the search at n = 40). So those stages run with one numba thread (a thread-local setting) and
one OpenBLAS thread (``openblas_set_num_threads_local``, thread local too, OpenBLAS 0.3.27 or
newer: the builds that NumPy and SciPy wheels bundle). Where that function is not found (another
BLAS, another platform) only the numba setting applies.

Batch kernels run on :func:`kernel_threads` threads: the cores this process may run on
(``os.sched_getaffinity``) less those other processes keep busy (the load average), never more
than numba was started with (``NUMBA_NUM_THREADS``, which a Dask worker sets to its share). Two
threads on a core that another process also wants make each parallel loop wait for the thread
that was descheduled; one thread per free core does not (:func:`sized` applies it to a block).

The batch kernels are plain compiled loops over a range of poses that release the GIL
(``nogil``); :func:`run_blocks` hands their blocks to a small pool of Python threads. Numba's
``parallel=True`` would do the same, but its parallel loops took about half as long again
to compile as the whole kernel (``scripts/bench/bench_first_run.py --kernels``), which every
new user waits for once. The chain kernels (Jacobians, tip poses) run the same way.
"""

from __future__ import annotations

import contextlib
import ctypes
import itertools
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

_LIBRARIES: dict[str, Any] = {}


#: The last scan of the loaded libraries, keyed by the number of imported modules: reading
#: /proc/self/maps costs far more than the small solves :func:`serial` wraps, so it is read
#: again only after an import (which may have loaded another OpenBLAS).
_SCAN: dict[str, Any] = {"modules": -1, "setters": []}


def _openblas_setters() -> list[Any]:
    """``openblas_set_num_threads_local`` of every OpenBLAS loaded in this process."""
    modules = len(sys.modules)
    if _SCAN["modules"] == modules:
        return list(_SCAN["setters"])
    setters = _scan_openblas()
    _SCAN["modules"], _SCAN["setters"] = modules, setters
    return list(setters)


def _scan_openblas() -> list[Any]:
    """Find ``openblas_set_num_threads_local`` in every OpenBLAS of ``/proc/self/maps``."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as handle:
            paths = {line.split()[-1] for line in handle if "openblas" in line.lower()}
    except OSError:
        return []
    setters = []
    for path in sorted(p for p in paths if p.startswith("/")):
        if path not in _LIBRARIES:
            try:
                lib = ctypes.CDLL(path, mode=getattr(os, "RTLD_NOLOAD", 0) | ctypes.RTLD_LOCAL)
                setter = lib.openblas_set_num_threads_local
                setter.argtypes = [ctypes.c_int]
                setter.restype = ctypes.c_int
            except (OSError, AttributeError):
                setter = None
            _LIBRARIES[path] = setter
        if _LIBRARIES[path] is not None:
            setters.append(_LIBRARIES[path])
    return setters


def cores_available() -> int:
    """The cores this process may run on (its CPU affinity; ``os.cpu_count()`` elsewhere)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def load_average() -> float:
    """The 1-minute load average (runnable processes), 0 where the system does not say."""
    try:
        return float(os.getloadavg()[0])
    except (OSError, AttributeError):
        return 0.0


def free_threads(cores: int, load: float, cap: int | None = None, *, own: float = 0.0) -> int:
    """Threads for a parallel kernel: one per core not kept busy by other processes.

    Args:
        cores: Cores this process may run on.
        load: The load average, which counts this process's own runnable threads too.
        cap: At most this many (numba's thread count; ``None``: no cap).
        own: This process's share of ``load`` (its threads that were running), not counted as
            other processes' work.

    Returns:
        ``cores - floor(load - own)`` clipped to ``[1, min(cores, cap)]``: a core counts as
        busy only when a whole process keeps it so. 2 cores at load 0.6 give 2 threads, at
        load 1.0 one free core and 1 thread, at load 4 still 1.
    """
    busy = max(0.0, load - own)
    free = cores - math.floor(busy)
    top = cores if cap is None else min(cores, cap)
    return max(1, min(top, free))


class OwnLoad:
    """This process's share of the load average: its busy threads, averaged as the kernel
    averages the load (exponentially, over a minute), from its CPU time.

    Without it a process that keeps both cores busy would read its own load as other
    processes' work and shrink to one thread on a quiet machine.
    """

    #: The time constant of the 1-minute load average [s].
    WINDOW = 60.0

    def __init__(self, wall: float, cpu: float) -> None:
        self.wall = wall
        self.cpu = cpu
        self.value = 0.0

    def update(self, wall: float, cpu: float) -> float:
        """Fold in the CPU time [s] used since the last update, at wall time ``wall`` [s]."""
        elapsed = wall - self.wall
        if elapsed > 0:
            busy = max(0.0, cpu - self.cpu) / elapsed
            keep = math.exp(-elapsed / self.WINDOW)
            self.value = self.value * keep + busy * (1.0 - keep)
            self.wall, self.cpu = wall, cpu
        return self.value


_OWN = OwnLoad(time.monotonic(), time.process_time())


def kernel_threads() -> int:
    """:func:`free_threads` of this process now (affinity, load average less its own share,
    numba's cap)."""
    import numba

    own = _OWN.update(time.monotonic(), time.process_time())
    cap = int(getattr(numba.config, "NUMBA_NUM_THREADS"))  # noqa: B009 (untyped module)
    return free_threads(cores_available(), load_average(), cap, own=own)


@contextlib.contextmanager
def sized(batch: int, small: int) -> Iterator[None]:
    """Within the block numba's parallel loops use :func:`kernel_threads` threads, or one
    (with OpenBLAS on one too: :func:`serial`) for a batch of fewer than ``small`` items."""
    if batch < small:
        with serial():
            yield
        return
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(min(before, kernel_threads()))
    try:
        yield
    finally:
        numba.set_num_threads(before)


@contextlib.contextmanager
def serial(active: bool = True) -> Iterator[None]:
    """Within the block, numba's parallel loops and OpenBLAS run on the calling thread only.

    Args:
        active: When false, do nothing (so callers can decide by the size of the work).
    """
    if not active:
        yield
        return
    import numba

    before = numba.get_num_threads()
    setters = _openblas_setters()
    previous = [setter(1) for setter in setters]
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)
        for setter, value in zip(setters, previous, strict=True):
            setter(value)


#: The pool :func:`run_blocks` uses, created on first use (``[pool, its threads]``), and its
#: lock.
_POOL: list[Any] = []
_POOL_LOCK = threading.Lock()


def _pool(workers: int) -> ThreadPoolExecutor:
    """A pool of at least ``workers`` threads (a larger one replaces a smaller one)."""
    with _POOL_LOCK:
        if not _POOL or _POOL[1] < workers:
            if _POOL:
                _POOL[0].shutdown(wait=False)
            _POOL[:] = [ThreadPoolExecutor(workers, thread_name_prefix="ftarm-kernel"), workers]
        pool: ThreadPoolExecutor = _POOL[0]
        return pool


def run_blocks(work: Callable[[int], None], blocks: int, threads: int) -> None:
    """Call ``work(k)`` for ``k`` in ``range(blocks)`` on up to ``threads`` threads.

    Blocks are handed out one at a time (dynamic scheduling: a thread slowed by other
    processes takes fewer of them); the calling thread takes part, so nothing waits for a
    busy pool. ``work`` should release the GIL (a ``nogil`` kernel) and must write only its
    own block's results. With one thread, or one block, everything runs on the calling
    thread.

    Args:
        work: What to do for block ``k``.
        blocks: How many blocks.
        threads: At most this many threads (numba's thread count, see :func:`sized`).

    Raises:
        Whatever ``work`` raises (after every thread has stopped).
    """
    helpers = min(max(1, threads), blocks, cores_available()) - 1
    if helpers <= 0:
        for k in range(blocks):
            work(k)
        return
    counter = itertools.count()  # next() on it is atomic under the GIL

    def loop() -> None:
        while (k := next(counter)) < blocks:
            work(k)

    pool = _pool(helpers)
    futures = [pool.submit(loop) for _ in range(helpers)]
    try:
        loop()
    finally:
        for future in futures:
            future.result()
