"""Compiled kernels (numba), grouped by concept, and what it costs to have them.

- :mod:`ftarm._kernels.svd`: the single-failure measures of a batch of Jacobians;
- :mod:`ftarm._kernels.chain`: the Jacobians of a batch of poses of a serial chain;
- :mod:`ftarm._kernels.direct`: the same measures by direct NumPy SVDs, for single poses and
  small batches, which then never wait for a compiler.

Numba compiles a kernel on its first call and caches the machine code beside the module
(``__pycache__``), so only the first batch run after an install pays for it. This package
imports numba only when a compiled kernel is used: ``import ftarm`` and single-pose work do
not.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Literal

#: Below this many poses, the measures and Jacobians are computed without compiled kernels.
SMALL_BATCH = 32

#: How a batch is computed: ``"compiled"`` (numba kernels), ``"direct"`` (NumPy and
#: Pinocchio, nothing to compile) or ``"auto"`` (compiled from :data:`SMALL_BATCH` poses on).
#: Work done in chunks (workspace audits, the pose search) asks for ``"compiled"`` so that
#: its results do not depend on the chunk size.
Method = Literal["auto", "compiled", "direct"]

METHODS: tuple[str, ...] = ("auto", "compiled", "direct")


def use_compiled(method: str, batch: int) -> bool:
    """Whether ``method`` means the compiled kernels for a batch of ``batch`` poses.

    Raises:
        ValueError: for a method that is not one of :data:`METHODS`.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {', '.join(METHODS)}")
    return method == "compiled" or (method == "auto" and batch >= SMALL_BATCH)


_KERNELS = (
    ("svd", "_single_failure_kernel"),
    ("chain", "chain_jacobians"),
    ("chain", "chain_kinematics"),
)


def kernels_cached() -> bool:
    """Whether numba's on-disk cache holds every compiled kernel (a guess by its index files).

    Looks in the package's ``__pycache__``, or under ``NUMBA_CACHE_DIR`` when that is set.
    """
    tag = f"py{sys.version_info.major}{sys.version_info.minor}"
    folder = os.environ.get("NUMBA_CACHE_DIR")
    for module, name in _KERNELS:
        pattern = f"{module}.{name}-*.{tag}.nbi"  # numba names it after the source line too
        if folder:
            found = any(Path(folder).rglob(pattern))  # numba mirrors the source folder there
        else:
            found = any((Path(__file__).parent / "__pycache__").glob(pattern))
        if not found:
            return False
    return True


def warm_up() -> float:
    """Compile (or load from the cache) every kernel for the types ftarm passes them.

    Returns:
        The seconds it took [s].
    """
    import numpy as np

    start = time.perf_counter()
    from ftarm._kernels.chain import chain_jacobians, chain_kinematics
    from ftarm._kernels.svd import single_failure_batch

    single_failure_batch(np.ones((1, 1, 2)), 1e-12)
    eye = np.eye(3)
    chain = (
        np.zeros((1, 1)),
        eye[None].copy(),
        np.zeros((1, 3)),
        np.array([[0.0, 0.0, 1.0]]),
        np.zeros(1, dtype=np.bool_),
        eye.copy(),
        np.zeros(3),
    )
    chain_jacobians(*chain)
    chain_kinematics(*chain)
    return time.perf_counter() - start
