"""A Dask cluster started as a user starts one: ``dask scheduler`` and ``dask worker`` processes.

The tests that need a running scheduler start it here (CI has no cluster). Everything listens
on 127.0.0.1. The workers run in a temporary folder, so they import ftarm from the installed
package, not from the checkout. Every wait is bounded and fails with a message saying what
did not happen.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

#: Generous bounds for a loaded 2-core machine [s].
START_TIMEOUT = 600.0


def _die_with_parent() -> None:
    """In the child, before exec: SIGKILL it when the test process dies (Linux prctl).

    Without it a pytest run that is killed (CI's timeout, Ctrl-C twice) leaves the scheduler
    and the nannies running, re-parented to init. A nanny's worker exits with its nanny.
    """
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


class DaskProcesses:
    """A scheduler and workers in their own process groups.

    Args:
        folder: Where the scheduler file and the logs go (the workers' working folder).
        workers: How many ``dask worker`` processes to start.
    """

    def __init__(self, folder: Path, workers: int = 2) -> None:
        self.folder = folder
        self.scheduler_file = folder / "scheduler.json"
        self.procs: list[subprocess.Popen[bytes]] = []
        self.scheduler = self._start(
            "scheduler",
            [
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(self.scheduler_file),
            ],
        )
        self.address = self._wait_for_address()
        self.workers = [
            self._start(
                f"worker{i}",
                [
                    "worker",
                    self.address,
                    "--host",
                    "127.0.0.1",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--name",
                    f"w{i}",
                ],
            )
            for i in range(workers)
        ]

    def _start(self, name: str, args: list[str]) -> subprocess.Popen[bytes]:
        log = (self.folder / f"{name}.log").open("wb")
        proc = subprocess.Popen(
            [sys.executable, "-m", "dask", *args],
            cwd=self.folder,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # its own process group: kill the nanny and its worker
            preexec_fn=_die_with_parent,
        )
        self.procs.append(proc)
        return proc

    def _wait_for_address(self) -> str:
        deadline = time.monotonic() + START_TIMEOUT
        while time.monotonic() < deadline:
            if self.scheduler.poll() is not None:
                raise AssertionError(f"dask scheduler exited: {self.log('scheduler')}")
            with contextlib.suppress(OSError, ValueError, KeyError):
                return str(json.loads(self.scheduler_file.read_text())["address"])
            time.sleep(0.1)
        raise AssertionError(f"dask scheduler wrote no address in {START_TIMEOUT:g} s")

    def log(self, name: str) -> str:
        """The tail of a process's log."""
        path = self.folder / f"{name}.log"
        return path.read_text(errors="replace")[-3000:] if path.exists() else "(no log)"

    def client(self) -> object:
        """A client of the scheduler that waits until every worker has joined."""
        from distributed import Client

        client = Client(self.address, timeout=START_TIMEOUT, set_as_default=False)
        try:
            client.wait_for_workers(len(self.workers), timeout=START_TIMEOUT)
        except Exception:
            logs = " | ".join(self.log(f"worker{i}") for i in range(len(self.workers)))
            client.close()
            message = f"the workers did not join in {START_TIMEOUT:g} s: {logs}"
            raise AssertionError(message) from None
        return client

    def kill_worker(self, i: int) -> None:
        """SIGKILL worker ``i`` and its nanny, as a crash or a lost machine would."""
        proc = self.workers[i]
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)

    def close(self) -> None:
        """Stop every process (workers first)."""
        for proc in reversed(self.procs):
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGTERM)
        for proc in reversed(self.procs):
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=30)


@contextlib.contextmanager
def dask_processes(folder: Path, workers: int = 2) -> Iterator[DaskProcesses]:
    """Start a scheduler and ``workers`` workers; stop them all at the end."""
    folder.mkdir(parents=True, exist_ok=True)
    cluster = DaskProcesses(folder, workers)
    try:
        yield cluster
    finally:
        cluster.close()
