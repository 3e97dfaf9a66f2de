"""Tests of ftarm._threads: small solves on the calling thread, and the cached library scan."""

from __future__ import annotations

import math
import threading
import time

import numba
import numpy as np
import pytest
import scipy.linalg  # noqa: F401  (loads SciPy's OpenBLAS, as the search does)

from ftarm import _threads


def test_serial_runs_numba_on_one_thread_and_restores_it() -> None:
    before = numba.get_num_threads()
    with _threads.serial():
        assert numba.get_num_threads() == 1
        np.linalg.svd(np.eye(3))  # BLAS work inside the block
    assert numba.get_num_threads() == before
    with _threads.serial(False):
        assert numba.get_num_threads() == before


def test_the_library_scan_is_read_again_only_after_an_import(monkeypatch) -> None:
    scans: list[int] = []
    real = _threads._scan_openblas

    def counting() -> list:
        scans.append(1)
        return real()

    monkeypatch.setattr(_threads, "_scan_openblas", counting)
    monkeypatch.setitem(_threads._SCAN, "modules", -1)
    first = _threads._openblas_setters()
    for _ in range(100):
        with _threads.serial():
            pass
    assert len(scans) == 1  # 100 blocks, one read of /proc/self/maps
    assert _threads._openblas_setters() == first
    import sys
    import types

    monkeypatch.setitem(sys.modules, "ftarm_test_new_module", types.ModuleType("x"))
    _threads._openblas_setters()
    assert len(scans) == 2  # an import may have loaded another OpenBLAS: scanned again


# --------------------------------------------------------------------------------------------
# Threads sized to the free cores (deterministic: the load and the cores are given)
# --------------------------------------------------------------------------------------------


def test_one_thread_per_free_core() -> None:
    free = _threads.free_threads
    assert free(2, 0.0) == 2
    assert free(2, 0.4) == 2  # a quiet machine
    assert free(2, 0.9) == 2  # short jobs now and then: no core is taken
    assert free(2, 1.0) == 1  # one core busy elsewhere
    assert free(2, 4.0) == 1  # oversubscribed: never fewer than one
    assert free(8, 3.2) == 5
    assert free(8, 0.0, cap=3) == 3  # numba's (or a Dask worker's) thread count
    assert free(2, 2.0, own=2.0) == 2  # this process's own threads are not others' work
    assert free(2, 3.0, own=1.0) == 1


def test_own_load_follows_the_cpu_time_like_the_load_average() -> None:
    own = _threads.OwnLoad(wall=0.0, cpu=0.0)
    assert own.update(0.0, 0.0) == 0.0  # no time has passed
    # two busy threads for one window: 2 (1 - 1/e), as the kernel's load average would read
    value = own.update(60.0, 120.0)
    assert math.isclose(value, 2.0 * (1.0 - math.exp(-1.0)))
    for t in range(1, 20):  # busy much longer: it approaches 2
        value = own.update(60.0 + 60.0 * t, 120.0 + 120.0 * t)
    assert math.isclose(value, 2.0, rel_tol=1e-6)
    idle = own.update(60.0 * 20 + 600.0, 120.0 * 20)  # ten idle minutes
    assert idle < 2.0 * math.exp(-9.0)


def test_kernel_threads_reads_the_load_less_this_process(monkeypatch) -> None:
    monkeypatch.setattr(_threads, "cores_available", lambda: 2)
    monkeypatch.setattr(_threads, "load_average", lambda: 4.0)
    monkeypatch.setattr(_threads, "_OWN", _threads.OwnLoad(time.monotonic(), time.process_time()))
    assert _threads.kernel_threads() == 1
    monkeypatch.setattr(_threads, "load_average", lambda: 0.2)
    assert _threads.kernel_threads() == min(2, numba.config.NUMBA_NUM_THREADS)


def test_sized_blocks_use_the_free_threads_and_restore_them(monkeypatch) -> None:
    before = numba.get_num_threads()
    monkeypatch.setattr(_threads, "kernel_threads", lambda: 1)
    with _threads.sized(10_000, small=64):
        assert numba.get_num_threads() == 1
    assert numba.get_num_threads() == before
    monkeypatch.setattr(_threads, "kernel_threads", lambda: 64)
    with _threads.sized(10_000, small=64):
        assert numba.get_num_threads() == before  # never more than numba has
    with _threads.sized(10, small=64):
        assert numba.get_num_threads() == 1  # a small batch: one thread
    assert numba.get_num_threads() == before


def test_run_blocks_calls_every_block_once_on_the_threads_asked_for(monkeypatch) -> None:
    monkeypatch.setattr(_threads, "cores_available", lambda: 4)
    for threads in (1, 2, 4):
        seen: list[tuple[int, int]] = []
        gate = threading.Barrier(min(threads, 4)) if threads > 1 else None

        def work(k: int, seen=seen, gate=gate) -> None:
            if gate is not None and k < gate.parties:
                gate.wait(
                    timeout=600
                )  # the first blocks meet: they run side by side (a hang guard)
            seen.append((k, threading.get_ident()))

        _threads.run_blocks(work, 37, threads)
        assert sorted(k for k, _ in seen) == list(range(37))
        assert len({ident for _, ident in seen}) == threads
    _threads.run_blocks(seen.append, 0, 2)  # no blocks: nothing to do
    assert len(seen) == 37


def test_run_blocks_raises_what_a_block_raised() -> None:
    def work(k: int) -> None:
        if k == 5:
            raise ValueError("block 5")

    for threads in (1, 2):
        with pytest.raises(ValueError, match="block 5"):
            _threads.run_blocks(work, 20, threads)
