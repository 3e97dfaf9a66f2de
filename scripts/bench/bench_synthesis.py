"""How long one synthesis takes, for every (task, n) the README lists: the bar is 30 s for n <= 8.

Run: python scripts/bench/bench_synthesis.py [--failures 1] [--cases planar:3,pose:8]

Each case is ``ftarm.synthesize(task, n)`` with its defaults (the family search of the
``ftarm synthesize`` command), timed once after a warm-up that compiles the kernels. Beside
each time: a fixed reference workload measured just before it in the same run (100,000 Panda
Jacobians and their single-failure measures) and the ratio, so that a loaded machine shows
as a slower reference rather than only as a slower synthesis.
"""

from __future__ import annotations

import argparse
import os
import time

from ftarm.arm.arm import load_arm
from ftarm.measures.locked import fault_tolerance
from ftarm.synthesis.builder import COVERED, synthesize

#: The bar [s] for n <= 8.
BAR = 30.0


def reference_seconds() -> float:
    """A fixed workload: 100,000 Panda pose Jacobians and their single-failure measures."""
    arm = load_arm("panda")
    Q = arm.sample(100_000)
    start = time.perf_counter()
    fault_tolerance(arm.jacobians(Q))
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--failures", type=int, default=1)
    parser.add_argument("--cases", help="comma-separated task:n (default: the issue's)")
    args = parser.parse_args()
    cases = COVERED
    if args.cases:
        cases = tuple((c.split(":")[0], int(c.split(":")[1])) for c in args.cases.split(","))
    synthesize("planar", 3, designs=1, orders=1)  # compile the kernels
    reference_seconds()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores\n")
    print(
        "| task | n | failures | seconds | efficiency | attainable | L [m] | neighbourhood [rad] "
        "| workspace median | reference [s] | ratio |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    worst = 0.0
    for task, n in cases:
        ref = reference_seconds()
        start = time.perf_counter()
        arm = synthesize(task, n, failures=args.failures)
        seconds = time.perf_counter() - start
        if n <= 8:
            worst = max(worst, seconds)
        print(
            f"| {task} | {n} | {args.failures} | {seconds:.1f} | {arm.efficiency:.6f} | "
            f"{str(arm.attainable).lower()} | {arm.length:.4f} | {arm.neighbourhood_radius:.3f} "
            f"| {arm.workspace_median:.4f} | {ref:.2f} | {seconds / ref:.0f} |"
        )
    verdict = "within" if worst <= BAR else "OVER"
    print(f"\nslowest case with n <= 8: {worst:.1f} s ({verdict} the {BAR:.0f} s bar)")


if __name__ == "__main__":
    main()
