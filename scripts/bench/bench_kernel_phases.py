"""Where the single-failure kernel's time goes: its steps, one thread, CPU time per pose.

Run: python scripts/bench/bench_kernel_phases.py [--lanes L] [--poses N]

The measures kernel is four compiled steps that Python calls on each block of poses
(``ftarm._kernels.svd.STEPS``: loading and scaling, the Householder QR, the Jacobi sweeps, the
finish: singular values, shares, secular solves, directions and the reported measures). This
times each step on the same Panda 6-D Jacobians, block by block as the kernel runs them (a
block's arrays stay in the cache from step to step), on one numba thread in CPU time, best of
5, and the whole kernel (whose time over the steps' sum is the blocks' work arrays and
threads). ``--lanes L`` sets the poses swept in lockstep (``_LANES``) in a copy of the module,
compiled in a temporary cache.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numpy as np

import ftarm

ROOT = Path(__file__).resolve().parents[2]


def module_with_lanes(lanes: int, folder: Path) -> ModuleType:
    """A copy of ``ftarm/_kernels/svd.py`` with ``_LANES = lanes``, compiled without a cache."""
    text = (ROOT / "ftarm" / "_kernels" / "svd.py").read_text(encoding="utf-8")
    if text.count("\n_LANES = ") != 1:
        raise SystemExit("bench_kernel_phases: no _LANES constant to set")
    start = text.index("\n_LANES = ") + len("\n_LANES = ")
    text = text[:start] + str(lanes) + text[text.index("\n", start) :]
    path = folder / "svd_lanes.py"
    path.write_text(text.replace("cache=True", "cache=False"), encoding="utf-8")
    spec = importlib.util.spec_from_file_location("svd_lanes", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def step_times(svd: ModuleType, J: np.ndarray, rounds: int = 5) -> dict[str, float]:
    """CPU seconds of each step over all of ``J``'s blocks, and of the whole kernel.

    Each block runs its steps in order as the kernel does (its arrays stay in the cache from one
    step to the next), each step timed on its own.
    """
    nb_, m, n = J.shape
    blocks = [(lo, min(nb_, lo + svd._BLOCK)) for lo in range(0, nb_, svd._BLOCK)]
    best = dict.fromkeys((*svd.STEPS, "whole kernel"), float("inf"))
    out = svd._outputs(nb_, m, n)
    for _ in range(rounds):
        spent = dict.fromkeys(svd.STEPS, 0.0)
        for lo, hi in blocks:
            arrays = svd._block_arrays(J, lo, hi)
            for step in svd.STEPS:
                t0 = time.process_time()
                svd._run_steps(J, 1e-12, lo, hi, out, (step,), arrays)
                spent[step] += time.process_time() - t0
        for step in svd.STEPS:
            best[step] = min(best[step], spent[step])
        t0 = time.process_time()
        svd.single_failure_batch(J, 1e-12)
        best["whole kernel"] = min(best["whole kernel"], time.process_time() - t0)
    return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lanes", type=int, help="Poses in lockstep (_LANES) in a copy.")
    parser.add_argument("--poses", type=int, default=20_000)
    args = parser.parse_args()
    import numba

    arm = ftarm.load_arm("panda")
    J = np.ascontiguousarray(arm.jacobians(arm.sample(args.poses, seed=1), method="compiled"))
    with tempfile.TemporaryDirectory() as tmp:
        if args.lanes:
            svd = module_with_lanes(args.lanes, Path(tmp))
        else:
            from ftarm._kernels import svd
        svd.single_failure_batch(J[:8], 1e-12)  # compile (or load)
        numba.set_num_threads(1)
        best = step_times(svd, J)
    us = {name: seconds / len(J) * 1e6 for name, seconds in best.items()}
    steps = ", ".join(f"{name} {us[name]:.2f}" for name in svd.STEPS)
    overhead = us["whole kernel"] - sum(us[name] for name in svd.STEPS)
    what = "this checkout" + (f" at {args.lanes} lanes" if args.lanes else "")
    print(
        f"{what}: {steps}; whole kernel {us['whole kernel']:.2f} us/pose ({overhead:+.2f} "
        f"over the steps' sum: blocks, calls, work arrays; one thread, CPU time, {len(J):,} "
        f"Panda 6-D poses; load average {os.getloadavg()[0]:.1f})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
