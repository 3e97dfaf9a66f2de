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
import subprocess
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


#: The batch kernels by name: (module, compiled function, seconds its compilation took on
#: the project's 2-core machine, quiet; ``scripts/bench/bench_first_run.py`` measures them).
KERNELS: dict[str, tuple[str, str, float]] = {
    "single_failure": ("svd", "_single_failure_kernel", 9.0),  # 14 s with numba's parfors
    "chain_jacobians": ("chain", "chain_jacobians", 7.0),
    "chain_kinematics": ("chain", "chain_kinematics", 5.0),
}

#: What batch measures need (audit, optimize, map): Jacobians and their measures. Iterative
#: solvers (reach, plan, a search with a target) use ``chain_kinematics`` too.
BATCH: tuple[str, ...] = ("single_failure", "chain_jacobians")


def kernels_cached(names: tuple[str, ...] | None = None) -> bool:
    """Whether numba's on-disk cache holds the kernels ``names`` (default: every one of
    :data:`KERNELS`), a guess by their index files.

    Looks in the package's ``__pycache__``, or under ``NUMBA_CACHE_DIR`` when that is set.
    """
    return not missing_kernels(names)


def missing_kernels(names: tuple[str, ...] | None = None) -> tuple[str, ...]:
    """The kernels of ``names`` (default: all) that numba's cache does not hold yet."""
    tag = f"py{sys.version_info.major}{sys.version_info.minor}"
    folder = os.environ.get("NUMBA_CACHE_DIR")
    missing = []
    for name in KERNELS if names is None else names:
        module, function, _ = KERNELS[name]
        pattern = f"{module}.{function}-*.{tag}.nbi"  # numba names it after the source line too
        if folder:
            found = any(Path(folder).rglob(pattern))  # numba mirrors the source folder there
        else:
            found = any((Path(__file__).parent / "__pycache__").glob(pattern))
        if not found:
            missing.append(name)
    return tuple(missing)


def compile_estimate(names: tuple[str, ...]) -> float:
    """Seconds [s] compiling ``names`` takes on a quiet 2-core machine, two at a time (this
    process and one helper process, :func:`warm_up`)."""
    times = sorted((KERNELS[name][2] for name in names), reverse=True)
    return max(sum(times[0::2]), sum(times[1::2]), 0.0)


def _compile(name: str) -> None:
    """Compile (or load from the cache) kernel ``name`` for the types ftarm passes it."""
    import numpy as np

    if name == "single_failure":
        from ftarm._kernels.svd import single_failure_batch

        single_failure_batch(np.ones((1, 1, 2)), 1e-12)
        return
    from ftarm._kernels import chain

    eye = np.eye(3)
    args = (
        np.zeros((1, 1)),
        eye[None].copy(),
        np.zeros((1, 3)),
        np.array([[0.0, 0.0, 1.0]]),
        np.zeros(1, dtype=np.bool_),
        eye.copy(),
        np.zeros(3),
    )
    getattr(chain, KERNELS[name][1])(*args)


def _import_path() -> str:
    """``PYTHONPATH`` for a helper process that imports this very ftarm."""
    here = str(Path(__file__).resolve().parents[2])
    rest = os.environ.get("PYTHONPATH")
    return here if not rest else os.pathsep.join((here, rest))


def warm_up(names: tuple[str, ...] | None = None, *, helper: bool = True) -> float:
    """Compile (or load from the cache) the kernels ``names`` (default: all of
    :data:`KERNELS`).

    Numba compiles on one core, so with two or more kernels to compile a helper process
    compiles half of them into the cache while this one compiles the rest; this process
    then loads the helper's from the cache. Nothing changes in the compiled code.

    Args:
        names: Keys of :data:`KERNELS`.
        helper: Whether a helper process may compile some of them.

    Returns:
        The seconds it took [s].
    """
    start = time.perf_counter()
    names = tuple(KERNELS) if names is None else names
    missing = missing_kernels(names)
    child = None
    if helper and len(missing) > 1 and (os.cpu_count() or 1) > 1:
        order = sorted(missing, key=lambda name: -KERNELS[name][2])
        mine, theirs = order[0::2], order[1::2]
        code = "import sys, ftarm._kernels as k; [k._compile(n) for n in sys.argv[1:]]"
        try:
            child = subprocess.Popen(
                [sys.executable, "-c", code, *theirs],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                env={**os.environ, "PYTHONPATH": _import_path()},
            )
        except OSError:  # no helper: compile everything here
            child = None
        else:
            for name in mine:
                _compile(name)
            child.wait()
    for name in names:  # what the helper compiled loads from the cache
        _compile(name)
    return time.perf_counter() - start
