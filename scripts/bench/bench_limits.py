"""Measure and choose the search of ``ftarm limits``: four searches side by side in one run.

Run: python scripts/bench/bench_limits.py [--seeds 3] [--cube-size 0.01]

On ``planar_3r`` (links 1/3 m, limits ±π) over -1:1,-1:1 at ``--cube-size``, the objective
``area``, for each seed: ``design_limits`` with method ``hybrid`` (the default: Nelder-Mead
from the best 6 of 400 random boxes, then a coordinate search), ``nelder-mead`` (no finish),
``coordinate`` (a coordinate search from each of the 6 instead) and ``random`` (the best of as
many random boxes as the hybrid scored: the same budget). Prints the FTW area each finds (scored
on every target), the boxes scored and the seconds, then the mean of each method. Times are of
a shared machine: compare them with each other, not with another run.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from ftarm.failure.limits import design_limits
from ftarm.failure.tolerant_workspace import PlanarChain


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--cube-size", type=float, default=0.01)
    args = parser.parse_args()
    chain = PlanarChain((1 / 3,) * 3, (-math.pi,) * 3, (math.pi,) * 3)
    s = args.cube_size
    xs = np.arange(-1 + s / 2, 1, s)
    X, Y = np.meshgrid(xs, xs)
    targets = np.stack([X.ravel(), Y.ravel()], axis=1)
    rows: dict[str, list[tuple[float, int, float]]] = {}
    for seed in range(args.seeds):
        budget = 0
        for method in ("hybrid", "nelder-mead", "coordinate", "random"):
            samples = budget if method == "random" else 400
            start = time.perf_counter()
            d = design_limits(
                chain,
                targets,
                cell=s * s,
                seed=seed,
                method=method,
                samples=samples,  # type: ignore[arg-type]
            )
            seconds = time.perf_counter() - start
            budget = budget or d.evaluations
            rows.setdefault(method, []).append((d.area, d.evaluations, seconds))
            print(f"seed {seed} {method:12s} area {d.area:.4f} m^2  {d.evaluations:5d} boxes  "
                  f"{seconds:6.1f} s", flush=True)  # fmt: skip
    print("\nmean over seeds:")
    for method, values in rows.items():
        a, n, t = (float(np.mean([v[i] for v in values])) for i in range(3))
        print(f"{method:12s} area {a:.4f} m^2 (worst {min(v[0] for v in values):.4f})  "
              f"{n:6.0f} boxes  {t:6.1f} s")  # fmt: skip


if __name__ == "__main__":
    main()
