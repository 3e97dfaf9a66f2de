"""Where the single-failure kernel's time goes: its phases, one thread, CPU time per pose.

Run: python scripts/bench/bench_kernel_phases.py [--against REV] [--lanes L] [--poses N]

Loads three copies of ``ftarm/_kernels/svd.py`` (or of git revision REV's with
``--against``) whose kernel stops after (1) loading, scaling and the Householder QR, (2) the
Jacobi sweeps, (3) everything (the finish: singular values, shares, secular solves,
directions, and the reported measures), and times each on the same Panda 6-D Jacobians on
one numba thread in CPU time, interleaved, best of 5. The differences are the phases' costs.
``--lanes L`` sets the poses swept in lockstep (``_LANES``) in the copies. The copies are
patched by text: a kernel whose loop no longer reads as expected stops the
script with an error rather than timing the wrong thing.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numpy as np

import ftarm

ROOT = Path(__file__).resolve().parents[2]
JACOBI = "        _jacobi_lanes(BL, GL, jwork)\n"
FINISH = "        for lane in range(count):\n            b = first + lane\n"


def phase_copies(text: str, folder: Path) -> list[ModuleType]:
    """Three copies of the kernel module ``text``, stopping after phase 1, 2 and 3."""
    if text.count(JACOBI) != 1 or text.count(FINISH) != 1:
        raise SystemExit("bench_kernel_phases: the kernel's loop changed; update the patches")
    modules = []
    for phase in (1, 2, 3):
        patched = text.replace(JACOBI, f"        if {phase} >= 2:\n    {JACOBI}")
        patched = patched.replace(FINISH, FINISH.replace("count", f"count if {phase} >= 3 else 0"))
        path = folder / f"phase{phase}.py"
        path.write_text(patched.replace("cache=True", "cache=False"), encoding="utf-8")
        spec = importlib.util.spec_from_file_location(f"phase{phase}", path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        modules.append(module)
    return modules


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", metavar="REV", help="Time git revision REV's kernel.")
    parser.add_argument("--lanes", type=int, help="Poses in lockstep (_LANES) in the copies.")
    parser.add_argument("--poses", type=int, default=20_000)
    args = parser.parse_args()
    import numba

    if args.against:
        text = subprocess.run(
            ["git", "-C", str(ROOT), "show", f"{args.against}:ftarm/_kernels/svd.py"],
            capture_output=True, text=True, check=True,
        ).stdout  # fmt: skip
    else:
        text = (ROOT / "ftarm" / "_kernels" / "svd.py").read_text(encoding="utf-8")
    if args.lanes:
        if text.count("\n_LANES = ") != 1:
            raise SystemExit("bench_kernel_phases: no _LANES constant to set")
        start = text.index("\n_LANES = ") + len("\n_LANES = ")
        text = text[:start] + str(args.lanes) + text[text.index("\n", start) :]
    arm = ftarm.load_arm("panda")
    J = np.ascontiguousarray(arm.jacobians(arm.sample(args.poses, seed=1), method="compiled"))
    with tempfile.TemporaryDirectory() as tmp:
        modules = phase_copies(text, Path(tmp))
        for module in modules:
            module.single_failure_measures(J[:8])  # compile
        numba.set_num_threads(1)
        best = [float("inf")] * 3
        for _ in range(5):
            for i, module in enumerate(modules):
                t0 = time.process_time()
                module.single_failure_measures(J)
                best[i] = min(best[i], time.process_time() - t0)
    us = [b / len(J) * 1e6 for b in best]
    what = (args.against or "this checkout") + (f" at {args.lanes} lanes" if args.lanes else "")
    print(
        f"{what}: load, scale and QR {us[0]:.2f}, Jacobi sweeps "
        f"{us[1] - us[0]:.2f}, finish and report {us[2] - us[1]:.2f}, total {us[2]:.2f} us/pose "
        f"(one thread, CPU time, {len(J):,} Panda 6-D poses; load average "
        f"{os.getloadavg()[0]:.1f})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
