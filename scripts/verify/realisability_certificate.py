"""The numerical certificate behind docs/theory.md, section 5.4: the 6-D task with 7 joints.

Run: python scripts/verify/realisability_certificate.py [--starts 200] [--maxmin-starts 20]

1. For n = 7, 8, 9: Levenberg-Marquardt on the 18 optimality equations of a revolute 6-D
   design (ftarm.synthesis.realisability.pose_equations) from seeded random joint frames. For n >= 8
   every start solves them; for n = 7 the least residual over all starts is reported.
2. For n = 7: the best efficiency over realisable columns (unit axis, free lever), by the
   smoothed max-min of ftarm.measures.maxmin from seeded random starts.

Everything is seeded (seed 0), so the printed figures are reproducible.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from ftarm.synthesis.realisability import Parametrisation, best_realisable, pose_equations_minimum


def equations(n: int, starts: int) -> tuple[float, float, int, float]:
    """(least residual, largest residual, starts that solve, seconds)."""
    rng = np.random.default_rng([0, n])
    start = time.perf_counter()
    residuals = [pose_equations_minimum(n, rng)[0] for _ in range(starts)]
    solved = sum(r < 1e-10 for r in residuals)
    return min(residuals), max(residuals), solved, time.perf_counter() - start


def best_efficiency(n: int, starts: int) -> list[float]:
    """Efficiency reached from each start of the realisable max-min (6-D task)."""
    rng = np.random.default_rng([1, n])
    param = Parametrisation("pose", n)
    ideal = math.sqrt((n - 6) / n)
    return [best_realisable(param, param.random(rng))[1] / ideal for _ in range(starts)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=200, help="starts of the equations")
    parser.add_argument("--maxmin-starts", type=int, default=20, help="starts of the max-min")
    args = parser.parse_args()
    print("| n | starts | solved | least residual | largest residual | seconds |")
    print("| --- | --- | --- | --- | --- | --- |")
    for n in (7, 8, 9):
        low, high, solved, seconds = equations(n, args.starts)
        print(f"| {n} | {args.starts} | {solved} | {low:.6g} | {high:.6g} | {seconds:.1f} |")
    values = best_efficiency(7, args.maxmin_starts)
    print(
        f"\nn = 7, best realisable efficiency over {args.maxmin_starts} starts: "
        f"max {max(values):.6f}, min {min(values):.6f}, median {float(np.median(values)):.6f}"
    )


if __name__ == "__main__":
    main()
