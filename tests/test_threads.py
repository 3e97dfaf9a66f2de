"""Tests of ftarm._threads: small solves on the calling thread, and the cached library scan."""

from __future__ import annotations

import numba
import numpy as np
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
