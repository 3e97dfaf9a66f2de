"""Benchmark of the pose search (issue 4's numbers), side by side in one run.

Run: python scripts/bench_optimize.py [--factor 100] [--skip-reference]

1. The planar 3R with sqrt(3) : sqrt(3) : 1 links reaches efficiency 1 (objective index).
2. `ftarm optimize panda` with defaults, end to end (a subprocess, start-up included).
3. The same search with an effort `--factor` times larger: the default must be within 0.5 %.
4. scipy's differential_evolution on the same objective and bounds, with scipy's defaults:
   ftarm must reach the same or a better value in at most a tenth of its time (the smallest
   effort of a ladder that does is reported). For information, also against
   differential_evolution vectorised over its population with ftarm's batched measures.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

import ftarm
from ftarm.defaults import DEFAULT_EFFORT
from ftarm.optimize import optimize_pose


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--factor", type=float, default=100.0, help="Reference effort factor.")
    parser.add_argument("--skip-reference", action="store_true", help="Skip the long run.")
    args = parser.parse_args()
    ok = True

    iso = optimize_pose(ftarm.load_arm("planar_3r_isotropic"), objective="index", effort=0.5)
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
        f"2. ftarm optimize panda (defaults, effort {DEFAULT_EFFORT:g}): worst case "
        f"{default['value']:.6f} in {cli_seconds:.2f} s end to end "
        f"(search {default['seconds']:.2f} s; bar: <= 10 s) "
        f"{'PASS' if cli_seconds <= 10 else 'FAIL'}"
    )
    ok &= cli_seconds <= 10

    arm = ftarm.load_arm("panda")
    if not args.skip_reference:
        t0 = time.perf_counter()
        ref = optimize_pose(arm, effort=DEFAULT_EFFORT * args.factor)
        ref_seconds = time.perf_counter() - t0
        gap = 1 - default["value"] / ref.value
        print(
            f"3. reference, effort x{args.factor:g}: worst case {ref.value:.6f} in "
            f"{ref_seconds:.1f} s; default is {100 * gap:.3f} % below "
            f"(bar: <= 0.5 %) {'PASS' if gap <= 0.005 else 'FAIL'}"
        )
        ok &= gap <= 0.005

    from scipy.optimize import differential_evolution

    def worst_case(q: np.ndarray) -> float:
        return -float(ftarm.fault_tolerance(arm.jacobian(q)).worst_case)

    def worst_cases(Q: np.ndarray) -> np.ndarray:
        # scipy passes the population as (n, S) when vectorized=True.
        return -ftarm.fault_tolerance(arm.jacobians(np.atleast_2d(Q.T))).worst_case

    bounds = list(zip(arm.lower, arm.upper, strict=True))
    worst_cases(np.tile(arm.pose("ready")[:, None], (1, 4)))  # load the compiled kernels
    contenders = []
    for label, kwargs in (
        ("scipy differential_evolution, defaults", {"func": worst_case}),
        (
            "the same, vectorised on ftarm's batches",
            {"func": worst_cases, "vectorized": True, "updating": "deferred"},
        ),
    ):
        t0 = time.perf_counter()
        de = differential_evolution(bounds=bounds, seed=0, **kwargs)
        contenders.append((label, -float(de.fun), time.perf_counter() - t0, int(de.nfev)))
    print("4. same objective (worst case) and bounds, one process:")
    print(f"   {'method':<44} {'worst case':>11} {'seconds':>9}")
    for label, value, seconds, _ in contenders:
        print(f"   {label:<44} {value:>11.6f} {seconds:>9.3f}")
    ladder = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 3.0)
    runs = []
    for effort in ladder:
        t0 = time.perf_counter()
        res = optimize_pose(arm, effort=effort)
        runs.append((effort, res.value, time.perf_counter() - t0))
        print(
            f"   {'ftarm optimize_pose, effort ' + format(effort, 'g') + '':<44} "
            f"{res.value:>11.6f} {runs[-1][2]:>9.3f}"
        )
    for label, value, seconds, _ in contenders:
        hit = next((r for r in runs if r[1] >= value - 1e-12), None)
        if hit is None:
            print(f"   vs {label}: no effort reached its value  FAIL")
            if label.endswith("defaults"):
                ok = False
            continue
        ratio = seconds / hit[2]
        verdict = "PASS" if ratio >= 10 else "FAIL"
        bar = (
            " (bar: same or better value in <= 1/10 of the time)"
            if label.endswith("defaults")
            else " (for information)"
        )
        print(
            f"   vs {label}: effort {hit[0]:g} reaches {hit[1]:.6f} >= {value:.6f} "
            f"in {hit[2]:.3f} s, {ratio:.1f}x less time{bar} {verdict}"
        )
        if label.endswith("defaults"):
            ok &= ratio >= 10
    print("all bars met" if ok else "SOME BARS MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
