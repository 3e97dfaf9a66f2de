"""Where the chunks of a sweep run: in this process, or on a Dask cluster, with the same answer.

Every heavy sweep (a workspace audit, the atlas, and the map, reach and family searches that
come next) is cut into chunks by the problem itself: :func:`plan_chunks` gives the same
chunks for the same problem whatever runs them. Each chunk is a pure function of its inputs,
and :meth:`Executor.run` hands the results to a merge function in chunk order. So the answer
does not depend on where, or in which order, the chunks ran.

- :class:`EmbeddedExecutor` (the default) runs the chunks one after the other in this process;
  the compiled kernels already use every core.
- :class:`DaskExecutor` sends them to a Dask cluster: one it starts on this machine
  (:meth:`DaskExecutor.local`, workers listening on 127.0.0.1 only) or a running one
  (:meth:`DaskExecutor.connect`, e.g. started with ``dask scheduler`` and ``dask worker``).
  A worker that dies costs only time: the scheduler reruns its chunks elsewhere. A chunk that
  raises stops the sweep with :class:`~ftarm.exceptions.ChunkError` naming the chunk (one that
  runs out of memory with :class:`~ftarm.exceptions.OutOfMemoryError`, naming the large
  allocation the sweep holds and its way out); the other chunks are cancelled. So are they
  on Ctrl-C.

Dask is optional (``pip install "ftarm[distributed]"``); it is imported only when a cluster is
asked for.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
import uuid
from abc import ABC, abstractmethod
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Any, TypeVar

from ftarm.checks import is_count
from ftarm.exceptions import (
    Allocation,
    ChunkError,
    ExecutorError,
    InvalidInputError,
    chunk_out_of_memory,
)

#: Seconds to wait for a scheduler to answer before giving up.
CONNECT_TIMEOUT = 10.0

#: Chunks in flight per worker thread on a cluster (bounds the scheduler's queue and the
#: results waiting to be merged in order).
IN_FLIGHT_PER_THREAD = 4

#: How to install the optional Dask dependency.
INSTALL_HINT = 'pip install "ftarm[distributed]"'

S = TypeVar("S")
T = TypeVar("T")
R = TypeVar("R")


@dataclass(frozen=True)
class Chunk:
    """A contiguous range ``[start, stop)`` of a sweep's items (poses, targets, rows...).

    Attributes:
        index: Position of the chunk in the plan (the merge order).
        start: First item.
        stop: One past the last item.
    """

    index: int
    start: int
    stop: int

    @property
    def size(self) -> int:
        """Number of items."""
        return self.stop - self.start

    def describe(self, items: str = "items") -> str:
        """``"poses 16384-32767"``: what the chunk covers, for messages."""
        return f"{items} {self.start}-{self.stop - 1}"


def plan_chunks(total: int, size: int) -> tuple[Chunk, ...]:
    """Cut ``total`` items into chunks of ``size`` (the last one may be smaller).

    The plan depends on the problem only, never on the number of workers.

    Raises:
        InvalidInputError: for ``total < 0`` or ``size < 1``.
    """
    if total < 0 or size < 1:
        raise InvalidInputError(f"cannot cut {total} items into chunks of {size}")
    return tuple(
        Chunk(i, start, min(start + size, total)) for i, start in enumerate(range(0, total, size))
    )


@dataclass(frozen=True)
class RunStats:
    """Where and how long the chunks of the last run ran.

    Attributes:
        chunks: Number of chunks.
        seconds: Wall time of the run [s].
        compute_seconds: Time spent inside the chunk functions, summed over chunks [s].
        by_worker: Chunks per worker (``"embedded"`` for this process).
    """

    chunks: int
    seconds: float
    compute_seconds: float
    by_worker: dict[str, int]


class Executor(ABC):
    """Runs the chunks of a sweep and merges the results in chunk order.

    Use it as a context manager; :meth:`close` releases a cluster the executor started.
    """

    #: Short name for messages: ``"embedded"``, ``"local"`` or ``"dask"``.
    kind: str = "embedded"

    #: Whether the chunks run in this process (then objects need not be made portable).
    in_process: bool = True

    def __init__(self) -> None:
        self.last_run: RunStats | None = None

    @abstractmethod
    def run(
        self,
        func: Callable[[S, T], R],
        shared: S,
        tasks: Sequence[T],
        merge: Callable[[int, R], None],
        *,
        describe: Callable[[T], str] = str,
        progress: Callable[[int], None] | None = None,
        held: Allocation | None = None,
    ) -> None:
        """Compute ``func(shared, task)`` for every task; ``merge(i, result)`` in task order.

        Args:
            func: A module-level function, pure in its arguments (it may run in another
                process, more than once if a worker dies).
            shared: The argument every task shares (sent once, e.g. a
                :class:`~ftarm.arm.portable.PortableArm`).
            tasks: One per chunk, each small and picklable.
            merge: Called with each task's index and result, in task order, in this process.
            describe: What a task covers, for the error that names a failed chunk.
            progress: Called with a task's index as soon as it completes (in any order).
            held: The large allocation the sweep holds while its chunks run (the map's
                per-cell arrays...): a chunk that runs out of memory names it and its way out.

        Raises:
            OutOfMemoryError: if a task ran out of memory (naming ``held``).
            ChunkError: if a task raised anything else (the other tasks are cancelled).
            ExecutorError: if the cluster lost the work.
        """

    @property
    def workers(self) -> int:
        """Worker processes the chunks can run on (1 for this process)."""
        return 1

    def describe(self) -> str:
        """One line: where the chunks run."""
        return "in this process"

    def summary(self) -> str | None:
        """One line on where the chunks of the last run ran (``None`` for this process)."""
        return None

    def close(self) -> None:
        """Release what the executor started (nothing for the embedded one)."""
        return None

    def __enter__(self) -> Executor:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class EmbeddedExecutor(Executor):
    """Runs every chunk in this process, one after the other, in order."""

    kind = "embedded"

    def run(
        self,
        func: Callable[[S, T], R],
        shared: S,
        tasks: Sequence[T],
        merge: Callable[[int, R], None],
        *,
        describe: Callable[[T], str] = str,
        progress: Callable[[int], None] | None = None,
        held: Allocation | None = None,
    ) -> None:
        """See :meth:`Executor.run`."""
        started = time.perf_counter()
        for i, task in enumerate(tasks):
            try:
                with one_blas_thread():
                    result = func(shared, task)
            except MemoryError as exc:
                raise chunk_out_of_memory(f"chunk {i} ({describe(task)})", exc, held) from exc
            except Exception as exc:
                stop = _stop_in(exc)
                if stop is not None:  # a signal inside a numba call: SystemError from the stop
                    raise stop from None
                raise ChunkError(i, describe(task), exc) from exc
            if progress is not None:
                progress(i)
            merge(i, result)
        seconds = time.perf_counter() - started
        self.last_run = RunStats(len(tasks), seconds, seconds, {"embedded": len(tasks)})


#: A local cluster gets at most this many worker processes per core (more only compete).
WORKERS_PER_CORE = 4


def max_local_workers() -> int:
    """The most worker processes a local cluster starts: :data:`WORKERS_PER_CORE` per core."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


#: Address schemes ftarm connects over (Dask's others, such as ucx://, need extra setup).
SCHEMES = ("tcp://", "tls://")


def _check_scheme(address: str) -> None:
    """A scheduler address ftarm can use: tcp://, or tls:// with Dask's TLS configuration.

    Raises:
        InvalidInputError: for another scheme, or tls:// without a certificate configured.
    """
    scheme = address.split("://", 1)[0] + "://" if "://" in address else ""
    if scheme and scheme not in SCHEMES:
        raise InvalidInputError(
            f"the scheduler address {address} uses {scheme}; ftarm connects over "
            f"{' or '.join(SCHEMES)} only: give tcp://HOST:PORT"
        )
    _check_host_port(address)
    if scheme == "tls://":
        import dask

        tls = dask.config.get("distributed.comm.tls", {}) or {}
        client = tls.get("client", {}) or {}
        if not (tls.get("ca-file") and client.get("cert")):
            raise InvalidInputError(
                f"the scheduler address {address} is tls://, but Dask has no TLS configuration "
                "(distributed.comm.tls.ca-file and .client.cert); set it up (docs/scaling.md) "
                "or use tcp://"
            )


def _check_host_port(address: str) -> None:
    """A scheduler address of the form ``[SCHEME://]HOST[:PORT]``: a host, a port 1-65535,
    an IPv6 host in brackets, nothing after the port.

    Checked before connecting: Dask's client fails on a malformed address only after its
    timeout, and the failed client then prints a traceback as the program exits.

    Raises:
        InvalidInputError: naming the address and the form to give.
    """
    import urllib.parse

    try:
        parts = urllib.parse.urlsplit(address if "://" in address else "tcp://" + address)
        host, port = parts.hostname, parts.port
    except ValueError:  # an unclosed IPv6 bracket, a port that is not a number or too large
        host = None
    else:
        if port == 0 or (port is None and parts.netloc.endswith(":")):
            host = None
        if parts.path or parts.query or parts.fragment:
            host = None
    if not host:
        raise InvalidInputError(
            f"the scheduler address {address} is not HOST:PORT; give tcp://HOST:PORT, with a "
            "port from 1 to 65535 (an IPv6 host in brackets: tcp://[::1]:8786)"
        )


def _connect(distributed: Any, address: str, timeout: float) -> Any:
    """A client of the scheduler at ``address``, or an error within about ``timeout`` seconds.

    The connection is made in a daemon thread, so a server that accepts the connection but
    never speaks Dask (an HTTP port) cannot hold the run; what a failed client prints when it
    is collected (a traceback from ``Client.__del__``) goes nowhere.

    Raises:
        ExecutorError: if no scheduler answered in time, or the connection failed.
    """
    outcome: list[Any] = []

    def attempt() -> None:
        try:
            outcome.append(distributed.Client(address, timeout=timeout, set_as_default=False))
        except Exception as exc:
            outcome.append(exc)

    previous = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None  # the failed client's __del__ complains
    try:
        thread = threading.Thread(target=attempt, name="ftarm-connect", daemon=True)
        thread.start()
        thread.join(timeout + 1.0)
        found = outcome[0] if outcome else None
        if found is not None and not isinstance(found, Exception):
            return found
        detail = (
            " ".join(str(found).split()) or type(found).__name__
            if found is not None
            else "no Dask handshake"
        )
        raise ExecutorError(
            f"cannot reach the Dask scheduler at {address} within {timeout:g} s ({detail}); "
            "check the address, and that 'dask scheduler' runs there"
        )
    finally:
        import gc

        gc.collect()
        sys.unraisablehook = previous


def _stop_in(exc: BaseException) -> BaseException | None:
    """A stop (``KeyboardInterrupt``, a SIGTERM's exception: not an ``Exception``) in the chain
    of causes of ``exc``, or ``None``. A signal handler that raises inside a compiled call makes
    the call fail with ``SystemError: ... returned a result with an exception set``, caused by
    the stop; the sweep was stopped, not broken."""
    seen: set[int] = set()
    link: BaseException | None = exc
    while link is not None and id(link) not in seen:
        if not isinstance(link, Exception) and not isinstance(link, GeneratorExit):
            return link
        seen.add(id(link))
        link = link.__cause__ or link.__context__
    return None


_CONTROLLER: list[Any] = []


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with one BLAS thread in numpy's and scipy's OpenBLAS (or MKL).

    Some of LAPACK's and SLSQP's results differ in the last bits with the number of BLAS
    threads, and that number differs between processes (Dask's nanny starts workers with
    ``OPENBLAS_NUM_THREADS=1``). A chunk runs like this everywhere, so its answer does not
    depend on the process it runs in. The matrices of a sweep are small: nothing is lost.
    """
    if not _CONTROLLER:
        import scipy.linalg  # noqa: F401  (load scipy's BLAS, so the limit reaches it too)
        from threadpoolctl import ThreadpoolController

        _CONTROLLER.append(ThreadpoolController())
    with _CONTROLLER[0].limit(limits=1, user_api="blas"):
        yield


#: One chunk at a time per worker process: the compiled kernels use every core of it, and
#: numba's workqueue threading layer must not be entered from two threads at once.
_CHUNK_LOCK = threading.Lock()


def _run_on_worker(func: Callable[[S, T], R], shared: S, task: T) -> tuple[str, float, R]:
    """Run one chunk where Dask placed it; return (worker address, seconds, result)."""
    try:
        from distributed import get_worker

        where = get_worker().address
    except (ImportError, ValueError):
        where = f"pid {os.getpid()}"
    with _CHUNK_LOCK, one_blas_thread():
        t0 = time.perf_counter()
        result = func(shared, task)
        seconds = time.perf_counter() - t0
    return where, seconds, result


def _identity(value: S) -> S:
    return value


def _warm_worker() -> float:
    """Load (or compile, the first time) ftarm's kernels in a worker; return the seconds."""
    from ftarm._kernels import warm_up

    return warm_up()


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise ExecutorError(
            f"running on a Dask cluster needs the distributed extra; install it with {INSTALL_HINT}"
        ) from None
    return distributed


class DaskExecutor(Executor):
    """Runs the chunks on a Dask cluster through a ``distributed.Client``.

    Build one with :meth:`local` (a cluster of this machine's processes for the run) or
    :meth:`connect` (a running scheduler).

    Args:
        client: A connected ``distributed.Client``.
        cluster: The cluster the executor started and closes (``None`` for a running one).
        kind: ``"local"`` or ``"dask"``, for messages.
        notes: Called with one-line notes (kernel loading, where the chunks ran).
    """

    in_process = False

    def __init__(
        self,
        client: Any,
        cluster: Any = None,
        *,
        kind: str = "dask",
        notes: Callable[[str], None] | None = None,
    ) -> None:
        super().__init__()
        self.client = client
        self.cluster = cluster
        self.kind = kind
        self._notes = notes
        self._warmed: set[str] = set()

    @classmethod
    def local(
        cls,
        workers: int,
        *,
        max_workers: int | None = None,
        notes: Callable[[str], None] | None = None,
    ) -> DaskExecutor:
        """Start a cluster of ``workers`` processes on this machine, listening on 127.0.0.1.

        Each worker has one thread; the compiled kernels in each use ``cores // workers``
        threads (``NUMBA_NUM_THREADS`` and ``OMP_NUM_THREADS``), so the machine is not
        oversubscribed. More than ``max_workers`` (default :func:`max_local_workers`) start
        ``max_workers``, with a note.

        Raises:
            InvalidInputError: for fewer than one worker, or a ``max_workers`` below 1.
            ExecutorError: without the distributed extra, or if the cluster does not start.
        """
        if not is_count(workers, 1):
            raise InvalidInputError(f"the number of workers must be at least 1, got {workers!r}")
        if max_workers is not None and not is_count(max_workers, 1):
            raise InvalidInputError(f"`max_workers` must be at least 1, got {max_workers!r}")
        cap = max_local_workers() if max_workers is None else max_workers
        if workers > cap:
            if notes is not None:
                notes(
                    f"{workers} workers is over {cap} ({WORKERS_PER_CORE} per core on this "
                    f"machine); starting {cap}"
                    if max_workers is None
                    else f"{workers} workers is over the cap of {cap}; starting {cap}"
                )
            workers = cap
        distributed = _import_distributed()
        import logging

        import dask

        threads = max(1, (os.cpu_count() or 1) // workers)
        try:
            with dask.config.set(LOCAL_HTTP_ROUTES):  # read as the scheduler and workers start
                cluster = _local_cluster(distributed, workers, threads, logging.ERROR)
            client = distributed.Client(cluster, set_as_default=False)
        except Exception as exc:
            raise ExecutorError(
                f"cannot start a local Dask cluster of {workers} workers: "
                f"{type(exc).__name__}: {' '.join(str(exc).split())}"
            ) from exc
        return cls(client, cluster, kind="local", notes=notes)

    @classmethod
    def connect(
        cls,
        address: str,
        *,
        timeout: float = CONNECT_TIMEOUT,
        notes: Callable[[str], None] | None = None,
    ) -> DaskExecutor:
        """Connect to a running scheduler (``tcp://host:port``, or ``tls://`` with Dask's TLS
        configuration, see docs/scaling.md).

        Raises:
            ExecutorError: without the distributed extra, or if nothing answers at
                ``address`` within ``timeout`` seconds.
        """
        distributed = _import_distributed()
        address = address.strip()
        if not address:
            raise InvalidInputError("the scheduler address is empty; give tcp://HOST:PORT")
        _check_scheme(address)
        client = _connect(distributed, address, timeout)
        return cls(client, None, kind="dask", notes=notes)

    # -- information --------------------------------------------------------------------
    @property
    def address(self) -> str:
        """The scheduler's address."""
        return str(self.client.scheduler.address)

    def worker_addresses(self) -> list[str]:
        """Addresses of the workers the scheduler knows now."""
        info = self.client.scheduler_info()
        return sorted(info.get("workers", {}))

    @property
    def workers(self) -> int:
        """Workers connected now."""
        return len(self.worker_addresses())

    def worker_threads(self) -> int:
        """Threads over all workers connected now."""
        info = self.client.scheduler_info().get("workers", {})
        return sum(int(w.get("nthreads", 1)) for w in info.values())

    def describe(self) -> str:
        """One line: where the chunks run."""
        return f"on {self.workers} Dask worker(s) of the scheduler at {self.address}"

    def _note(self, text: str) -> None:
        if self._notes is not None:
            self._notes(text)

    # -- work ---------------------------------------------------------------------------
    def warm_up(self) -> dict[str, float]:
        """Load ftarm's compiled kernels on every worker not warmed yet; say how long it took.

        numba compiles the kernels the first time a process uses them (seconds), then loads
        them from its cache. Doing it here makes that cost a stated line, not a slow first
        chunk.

        Returns:
            Seconds per newly warmed worker address.
        """
        todo = [w for w in self.worker_addresses() if w not in self._warmed]
        if not todo:
            if not self._warmed:
                self._note(f"dask: no workers at {self.address} yet; waiting for them")
            return {}
        try:
            seconds = self.client.run(_warm_worker, workers=todo)
        except Exception as exc:  # a worker that dies here is simply warmed again later
            self._note(f"dask: could not warm every worker ({type(exc).__name__}); continuing")
            return {}
        self._warmed.update(seconds)
        slowest = max(seconds.values(), default=0.0)
        self._note(
            f"dask: {len(seconds)} worker(s) at {self.address} loaded the compiled kernels in "
            f"{slowest:.1f} s (numba compiles them on a worker's first use, then caches them)"
        )
        return dict(seconds)

    def run(
        self,
        func: Callable[[S, T], R],
        shared: S,
        tasks: Sequence[T],
        merge: Callable[[int, R], None],
        *,
        describe: Callable[[T], str] = str,
        progress: Callable[[int], None] | None = None,
        held: Allocation | None = None,
    ) -> None:
        """See :meth:`Executor.run`.

        ``shared`` becomes one task of the graph that every chunk depends on: workers fetch it
        once, and if the worker holding it dies the scheduler simply recomputes it.
        """
        distributed = _import_distributed()
        self.warm_up()
        client = self.client
        token = uuid.uuid4().hex[:12]
        started = time.perf_counter()
        shared_future = client.submit(_identity, shared, key=f"ftarm-shared-{token}", pure=False)
        window = max(2, IN_FLIGHT_PER_THREAD * max(1, self.worker_threads()))
        index: dict[str, int] = {}
        futures: dict[int, Any] = {}
        done: dict[int, R] = {}
        by_worker: Counter[str] = Counter()
        compute = 0.0
        # Results come back with the completions, gathered in batches by the client's loop.
        queue = distributed.as_completed(loop=client.loop, with_results=True, raise_errors=False)
        submitted = merged = 0

        def submit(i: int) -> None:
            future = client.submit(
                _run_on_worker,
                func,
                shared_future,
                tasks[i],
                key=f"ftarm-chunk-{token}-{i}",
                pure=False,
            )
            index[future.key] = i
            futures[i] = future
            queue.add(future)

        try:
            while submitted < min(window, len(tasks)):
                submit(submitted)
                submitted += 1
            for future, value in queue:
                i = index[future.key]
                if future.status == "error":
                    cause = value if isinstance(value, BaseException) else _remote_error(future)
                    if isinstance(cause, MemoryError):
                        where = f"chunk {i} ({describe(tasks[i])}) on a worker"
                        raise chunk_out_of_memory(where, cause) from cause  # not this process
                    raise ChunkError(i, describe(tasks[i]), cause)
                if future.status != "finished":
                    raise ExecutorError(
                        f"chunk {i} ({describe(tasks[i])}) was {future.status} by the scheduler "
                        f"at {self.address}; rerun the sweep"
                    )
                where, seconds, result = value
                del futures[i]
                future.release()
                by_worker[where] += 1
                compute += seconds
                done[i] = result
                if progress is not None:
                    progress(i)
                if submitted < len(tasks):
                    submit(submitted)
                    submitted += 1
                while merged in done:
                    merge(merged, done.pop(merged))
                    merged += 1
        finally:
            pending = [f for f in futures.values() if not f.done()]
            if pending:
                client.cancel(pending, force=True)
            shared_future.release()
        self.last_run = RunStats(
            len(tasks), time.perf_counter() - started, compute, dict(sorted(by_worker.items()))
        )

    def summary(self) -> str | None:
        """One line on where the chunks of the last run ran, or ``None`` before any run."""
        if self.last_run is None:
            return None
        spread = ", ".join(f"{w}: {c}" for w, c in self.last_run.by_worker.items())
        return (
            f"dask: {self.last_run.chunks} chunk(s) ran on {len(self.last_run.by_worker)} "
            f"worker(s) ({spread})"
        )

    def close(self) -> None:
        """Close the client, and the cluster if this executor started it."""
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()


#: The HTTP pages of a local cluster: health and metrics only. Dask's defaults add the
#: scheduler's /info and /json pages (its workers, their logs, the tasks) and the static
#: files, served on a loopback port to any user of the machine.
LOCAL_HTTP_ROUTES = {
    "distributed.scheduler.http.routes": [
        "distributed.http.scheduler.prometheus",
        "distributed.http.health",
    ],
    "distributed.worker.http.routes": [
        "distributed.http.worker.prometheus",
        "distributed.http.health",
    ],
}


def _local_cluster(distributed: Any, workers: int, threads: int, log_level: int) -> Any:
    """A ``LocalCluster`` of ``workers`` one-thread processes on 127.0.0.1, no dashboard."""
    return distributed.LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        # no dashboard; the scheduler's small HTTP server on a free loopback port
        scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
        silence_logs=log_level,
        # Dask's nanny sets OMP_NUM_THREADS=1; numba's OpenMP layer follows it
        env={"NUMBA_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads)},
    )


def _remote_error(future: Any) -> BaseException:
    try:
        exc = future.exception()
    except Exception as err:  # the error itself could not be brought back
        return err
    return exc if isinstance(exc, BaseException) else RuntimeError(str(exc))


def open_executor(
    workers: int | None = None,
    scheduler: str | None = None,
    *,
    timeout: float = CONNECT_TIMEOUT,
    max_workers: int | None = None,
    notes: Callable[[str], None] | None = None,
) -> Executor:
    """The executor a user asked for: embedded, a local cluster, or a running scheduler.

    Args:
        workers: Start a local cluster of this many worker processes (127.0.0.1 only).
        scheduler: Address of a running Dask scheduler.
        timeout: Seconds to wait for the scheduler to answer.
        max_workers: Start at most this many local workers (default
            :func:`max_local_workers`); more are cut to it, with a note.
        notes: Called with one-line notes about the cluster.

    Returns:
        An executor; use it as a context manager.

    Raises:
        InvalidInputError: if both ``workers`` and ``scheduler`` are given.
        ExecutorError: without the distributed extra, or for an unreachable scheduler.
    """
    if workers is not None and scheduler is not None:
        raise InvalidInputError("give a number of local workers or a scheduler address, not both")
    if scheduler is not None:
        dask = DaskExecutor.connect(scheduler, timeout=timeout, notes=notes)
    elif workers is not None:
        dask = DaskExecutor.local(workers, max_workers=max_workers, notes=notes)
    else:
        return EmbeddedExecutor()
    try:
        dask.warm_up()
    except BaseException:
        dask.close()
        raise
    return dask


def resolve(executor: Executor | None) -> Executor:
    """``executor``, or the embedded one when it is ``None``."""
    return EmbeddedExecutor() if executor is None else executor
