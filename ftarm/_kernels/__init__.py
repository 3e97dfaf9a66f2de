"""Compiled kernels (numba), grouped by concept, and what it costs to have them.

- :mod:`ftarm._kernels.svd`: the single-failure measures of a batch of Jacobians;
- :mod:`ftarm._kernels.chain`: the Jacobians of a batch of poses of a serial chain;
- :mod:`ftarm._kernels.tips`: their tip poses alone (the workspace map);
- :mod:`ftarm._kernels.dls`: task errors and damped least-squares steps (inverse kinematics)
(single poses and batches under :data:`SMALL_BATCH` take the same measures by direct NumPy SVDs
in :mod:`ftarm.measures.locked`, and never wait for a compiler);
- :mod:`ftarm._kernels.inlining`: numba's inliner without its quadratic copy, while ftarm
  compiles them.

Numba compiles a kernel on its first call and caches the machine code beside the module
(``__pycache__``), so only the first batch run after an install pays for it. This package
imports numba only when a compiled kernel is used: ``import ftarm`` and single-pose work do
not. A command compiles only the kernels it calls (:data:`BATCH`, :data:`MAP`, :data:`IK`),
in helper processes that start with it (:func:`start_warm_up`) and compile while it loads its
arm and cell.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Literal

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


#: The compiled kernels by name: (module, compiled function, CPU seconds compiling it takes on
#: the project's 2-core machine, quiet, besides :data:`FIRST_COMPILE`). Every kernel ftarm
#: calls is here, so that what a command compiles is said and warmed.
KERNELS: dict[str, tuple[str, str, float]] = {
    # The measures' six steps (ftarm._kernels.svd.STEPS), each compiled on its own (as one
    # kernel: 16 s). Each figure is the CPU time compiling it took in one fresh process that
    # compiled every kernel in this order, with numba's inliner copying each scope once
    # (ftarm._kernels.inlining): `scripts/bench/bench_first_run.py --kernels --no-commands`,
    # its last rows, load 1.0 (the first kernel's figure less FIRST_COMPILE).
    "measures_load": ("svd", "_load_kernel", 0.6),
    "measures_qr": ("svd", "_qr_kernel", 1.1),
    "measures_sweeps": ("svd", "_sweeps_kernel", 1.3),
    "measures_roots": ("svd", "_roots_kernel", 2.6),
    "measures_directions": ("svd", "_directions_kernel", 1.8),
    "measures_finish": ("svd", "_finish_kernel", 1.8),
    "chain_jacobians": ("chain", "_jacobians_kernel", 1.5),  # 5 s more with numba's parfors
    "chain_kinematics": ("chain", "chain_kinematics", 1.5),
    "chain_tip_poses": ("tips", "_tip_poses_kernel", 1.2),
    "task_errors": ("dls", "task_errors", 1.1),
    "dls_steps": ("dls", "dls_steps", 1.8),
}

#: What the first compilation in a process costs on top of the kernel's own figure in
#: :data:`KERNELS` [s]: numba's import and set-up.
FIRST_COMPILE = 1.0

#: The single-failure measures of a batch of Jacobians
#: (:func:`ftarm._kernels.svd.single_failure_batch`): its six steps.
MEASURES: tuple[str, ...] = (
    "measures_load",
    "measures_qr",
    "measures_sweeps",
    "measures_roots",
    "measures_directions",
    "measures_finish",
)

#: The measures without the worst directions (``fault_tolerance(..., directions=False)``):
#: every step but theirs.
VALUES: tuple[str, ...] = tuple(name for name in MEASURES if name != "measures_directions")

#: What batch measures need (optimize, whose local search follows the worst directions
#: in its gradients; a trajectory audit): Jacobians and every measure.
BATCH: tuple[str, ...] = (*MEASURES, "chain_jacobians")

#: What a workspace audit needs: Jacobians and the measures without directions.
WORKSPACE: tuple[str, ...] = (*VALUES, "chain_jacobians")

#: What the workspace map needs: batch measures (its cells' searches follow gradients too)
#: and the tip poses it bins by.
MAP: tuple[str, ...] = (*BATCH, "chain_tip_poses")

#: What the damped least-squares inverse kinematics needs (reach, and plan's motions): tip
#: placements with Jacobians, task errors and steps; ``reach`` needs nothing else.
IK: tuple[str, ...] = ("chain_kinematics", "task_errors", "dls_steps")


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
    """Seconds [s] compiling ``names`` takes on a quiet 2-core machine, two at a time (shared
    as :func:`start_warm_up` and :func:`warm_up` share them between two processes)."""
    return max(
        (FIRST_COMPILE + sum(KERNELS[name][2] for name in share) for share in _shares(names, 2)),
        default=0.0,
    )


def _compile(name: str) -> None:
    """Compile (or load from the cache) kernel ``name`` for the types ftarm passes it, with
    numba's inliner copying each callee's scope once (:mod:`ftarm._kernels.inlining`)."""
    from ftarm._kernels.inlining import one_copy_of_each_scope

    with one_copy_of_each_scope():
        _compile_kernel(name)


def _compile_kernel(name: str) -> None:
    import numpy as np

    if name in MEASURES:
        from ftarm._kernels.svd import compile_step

        compile_step(name.removeprefix("measures_"))
        return
    if name in ("task_errors", "dls_steps"):
        _compile_dls(name)
        return
    from ftarm._kernels import chain, tips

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
    call: Any = {
        "chain_jacobians": chain.chain_jacobians,
        "chain_kinematics": chain.chain_kinematics,
        "chain_tip_poses": tips.chain_tip_poses,
    }[name]
    call(*args)


def _compile_dls(name: str) -> None:
    """Compile (or load) one of the inverse-kinematics kernels of :mod:`ftarm._kernels.dls`."""
    import numpy as np

    from ftarm._kernels import dls

    if name == "task_errors":
        rot = np.eye(3)[None].copy()
        dls.task_errors(rot, np.zeros((1, 3)), np.zeros((1, 3)), rot.copy(),
                        np.arange(3, dtype=np.int64), 1.0, True)  # fmt: skip
        return
    dls.dls_steps(np.ones((1, 1, 2)), np.ones((1, 1)), np.full(1, -1, dtype=np.int64),
                  np.zeros((1, 2)), np.full(2, -1.0), np.ones(2), np.ones(2, dtype=np.bool_),
                  np.ones(2), 0.5)  # fmt: skip


def _import_path() -> str:
    """``PYTHONPATH`` for a helper process that imports this very ftarm."""
    here = str(Path(__file__).resolve().parents[2])
    rest = os.environ.get("PYTHONPATH")
    return here if not rest else os.pathsep.join((here, rest))


#: What a helper process runs: compile the kernels named in its arguments, and stop as soon
#: as the process that started it is gone (its parent's pid is the first argument), so that no
#: helper outlives a crashed or killed command.
_HELPER = """
import os, sys, threading, time
parent = int(sys.argv[1])
def watch():
    while os.getppid() == parent:
        time.sleep(0.2)
    os._exit(0)
threading.Thread(target=watch, daemon=True).start()
import ftarm._kernels as k
for name in sys.argv[2:]:
    k._compile(name)
"""


def _shares(names: tuple[str, ...], ways: int) -> list[list[str]]:
    """``names`` split into ``ways`` lists of about equal compile time (longest first, each to
    the least loaded list)."""
    shares: list[list[str]] = [[] for _ in range(max(1, ways))]
    loads = [0.0] * len(shares)
    for name in sorted(names, key=lambda name: -KERNELS[name][2]):
        k = loads.index(min(loads))
        shares[k].append(name)
        loads[k] += KERNELS[name][2]
    return [share for share in shares if share]


def _helper(names: list[str]) -> subprocess.Popen[bytes] | None:
    """A helper process compiling ``names`` into the cache (``None`` if none could start)."""
    try:
        return subprocess.Popen(
            [sys.executable, "-c", _HELPER, str(os.getpid()), *names],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env={**os.environ, "PYTHONPATH": _import_path()},
        )
    except OSError:
        return None


class WarmUp:
    """Kernels compiling into the cache in helper processes while this one does other work.

    :func:`start_warm_up` starts one; :meth:`finish` waits for it and loads the kernels,
    :meth:`stop` ends the helpers that still run (when the command ends without needing the
    kernels). The compiled code is numba's either way: nothing changes in the results.
    """

    def __init__(
        self,
        names: tuple[str, ...],
        helpers: list[subprocess.Popen[bytes]],
        compiling: tuple[str, ...] = (),
        mine: tuple[str, ...] = (),
    ) -> None:
        #: The kernels :meth:`finish` makes ready.
        self.names = names
        #: Those the cache lacked at the start (what the helpers and this process compile).
        self.compiling = compiling
        #: This process's share, compiled in :meth:`finish` before it waits for the helpers.
        self.mine = mine
        self.started = time.perf_counter()
        self._helpers = helpers

    def running(self) -> bool:
        """Whether a helper process still runs."""
        return any(helper.poll() is None for helper in self._helpers)

    def finish(self) -> float:
        """Compile this process's share, wait for the helpers, then load (or compile here,
        what a helper did not) every kernel; return the seconds since the warm-up started [s]."""
        try:
            for name in self.mine:
                _compile(name)
        except BaseException:
            self.stop()
            raise
        for helper in self._helpers:
            helper.wait()
        self._helpers = []
        for name in self.names:
            _compile(name)
        return time.perf_counter() - self.started

    def stop(self) -> None:
        """End the helpers that still run and wait for them (no process is left behind).

        Numba writes each cache file under a temporary name and renames it, so a helper ended
        mid-compilation leaves no half-written kernel: the next run compiles that one again.
        """
        for helper in self._helpers:
            if helper.poll() is None:
                helper.terminate()
        for helper in self._helpers:
            helper.wait()
        self._helpers = []


def start_warm_up(names: tuple[str, ...], *, workers: int | None = None) -> WarmUp | None:
    """Start compiling the kernels of ``names`` that the cache lacks, in helper processes,
    and return at once.

    The kernels are shared between ``workers`` processes (default: one per core): helpers
    compile all shares but the lightest, which this process compiles in :meth:`WarmUp.finish`
    once its own setup is done (it imports numba then anyway; a helper more would cost its
    own import).

    Returns:
        The :class:`WarmUp`, or ``None`` when the cache holds every one of them already.
    """
    from ftarm._threads import cores_available

    missing = missing_kernels(names)
    if not missing:
        return None
    ways = workers if workers is not None else cores_available()
    shares = _shares(missing, ways)
    mine = min(shares, key=lambda share: sum(KERNELS[name][2] for name in share))
    others = [share for share in shares if share is not mine]
    helpers = [h for h in (_helper(share) for share in others) if h is not None]
    return WarmUp(names, helpers, missing, tuple(mine))


def warm_up(names: tuple[str, ...] | None = None, *, helper: bool = True) -> float:
    """Compile (or load from the cache) the kernels ``names`` (default: all of
    :data:`KERNELS`), and wait for them.

    Numba compiles on one core, so with two or more kernels to compile helper processes (one
    per further core) compile shares of them into the cache while this one compiles its own;
    this process then loads theirs from the cache. Nothing changes in the compiled code.

    Args:
        names: Keys of :data:`KERNELS`.
        helper: Whether helper processes may compile some of them.

    Returns:
        The seconds it took [s].
    """
    from ftarm._threads import cores_available

    names = tuple(KERNELS) if names is None else names
    shares = _shares(missing_kernels(names), cores_available() if helper else 1)
    helpers = [h for h in (_helper(share) for share in shares[1:]) if h is not None]
    warm = WarmUp(names, helpers, tuple(n for share in shares for n in share))
    try:
        for name in shares[0] if shares else ():
            _compile(name)
    except BaseException:
        warm.stop()
        raise
    return warm.finish()  # a share whose helper did not start compiles here
