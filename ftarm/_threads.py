"""Run small linear algebra on the calling thread only.

ftarm's pose search and nearest-design solver work on matrices of a few dozen rows, one at a
time. Waking a thread pool for each costs far more than the work, and on a loaded machine the
cost explodes: SLSQP on 41 variables takes 0.7 ms per iteration on one thread and 15 ms with
OpenBLAS's two threads contending with other processes (``scripts/bench/bench_optimize.py`` shows
the search at n = 40). So those stages run with one numba thread (a thread-local setting) and
one OpenBLAS thread (``openblas_set_num_threads_local``, thread local too, OpenBLAS 0.3.27 or
newer: the builds that NumPy and SciPy wheels bundle). Where that function is not found (another
BLAS, another platform) only the numba setting applies.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator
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
