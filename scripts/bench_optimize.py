"""Benchmark of the pose search (issue 4's numbers), side by side in one run.

Run: python scripts/bench_optimize.py [--factor 100] [--skip-reference]

1. The planar 3R with sqrt(3) : sqrt(3) : 1 links reaches efficiency 1 (objective index).
2. `ftarm optimize panda` with defaults, end to end (a subprocess, start-up included).
3. The same search with a budget `--factor` times larger: the default must be within 0.5 %.
4. scipy's differential_evolution on the same objective and bounds (vectorised over its
   population with ftarm's batched measures, so it is not handicapped): ftarm must reach the
   same or a better value in at most a tenth of its time.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

import ftarm
from ftarm.optimize import DEFAULT_BUDGET, optimize_pose


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--factor", type=float, default=100.0, help="Reference budget factor.")
    parser.add_argument("--skip-reference", action="store_true", help="Skip the long run.")
    args = parser.parse_args()
    ok = True

    iso = optimize_pose(ftarm.load_arm("planar_3r_isotropic"), objective="index", budget=0.5)
    eff = float(iso.measures.efficiency)
    print(
        f"1. planar_3r_isotropic, objective index: efficiency {eff:.12f} "
        f"(bar: >= 1 - 1e-6) {'PASS' if eff >= 1 - 1e-6 else 'FAIL'}"
    )
    ok &= eff >= 1 - 1e-6

    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "ftarm", "optimize", "panda", "--json"],
        check=True,
        capture_output=True,
        text=True,
    )
    cli_seconds = time.perf_counter() - t0
    default = json.loads(out.stdout)
    print(
        f"2. ftarm optimize panda (defaults, budget {DEFAULT_BUDGET:g} s): worst case "
        f"{default['value']:.6f} in {cli_seconds:.2f} s end to end "
        f"(search {default['seconds']:.2f} s; bar: <= 10 s) "
        f"{'PASS' if cli_seconds <= 10 else 'FAIL'}"
    )
    ok &= cli_seconds <= 10

    arm = ftarm.load_arm("panda")
    if not args.skip_reference:
        t0 = time.perf_counter()
        ref = optimize_pose(arm, budget=DEFAULT_BUDGET * args.factor)
        ref_seconds = time.perf_counter() - t0
        gap = 1 - default["value"] / ref.value
        print(
            f"3. reference, budget x{args.factor:g}: worst case {ref.value:.6f} in "
            f"{ref_seconds:.1f} s; default is {100 * gap:.3f} % below "
            f"(bar: <= 0.5 %) {'PASS' if gap <= 0.005 else 'FAIL'}"
        )
        ok &= gap <= 0.005

    from scipy.optimize import differential_evolution

    def negative_worst_case(Q: np.ndarray) -> np.ndarray:
        # scipy passes the population as (n, S) when vectorized=True.
        return -ftarm.fault_tolerance(arm.jacobians(np.atleast_2d(Q.T))).worst_case

    bounds = list(zip(arm.lower, arm.upper, strict=True))
    t0 = time.perf_counter()
    de = differential_evolution(
        negative_worst_case, bounds, seed=0, vectorized=True, updating="deferred"
    )
    de_seconds = time.perf_counter() - t0
    t0 = time.perf_counter()
    ours = optimize_pose(arm)
    our_seconds = time.perf_counter() - t0
    de_value = -float(de.fun)
    better = ours.value >= de_value - 1e-12
    faster = our_seconds <= de_seconds / 10
    print("4. same objective and bounds, one process:")
    print(f"   {'method':<34} {'worst case':>11} {'seconds':>9} {'evaluations':>12}")
    print(
        f"   {'scipy differential_evolution':<34} {de_value:>11.6f} {de_seconds:>9.2f} "
        f"{de.nfev:>12}"
    )
    print(
        f"   {'ftarm optimize_pose (defaults)':<34} {ours.value:>11.6f} {our_seconds:>9.2f} "
        f"{ours.convergence.samples:>12}+{ours.convergence.local_runs} local"
    )
    print(
        f"   value ratio {ours.value / de_value:.4f} (bar: >= 1), time ratio "
        f"{de_seconds / our_seconds:.1f}x (bar: >= 10x) "
        f"{'PASS' if better and faster else 'FAIL'}"
    )
    ok &= better and faster
    print("all bars met" if ok else "SOME BARS MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
