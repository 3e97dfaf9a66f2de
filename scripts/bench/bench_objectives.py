"""Measure what each pose-search objective costs, side by side in one run.

Run: python scripts/bench/bench_objectives.py [--robot panda] [--task pose] [--poses 4096]

For one chunk of the search's global stage (``--poses`` Sobol poses, the search's chunk size
by default): the Jacobians and locked measures every objective shares (compiled kernels), then
each objective's ``values_at`` on them; and for the local stage, one ``values_and_gradients_at``
at a pose with the Jacobian derivatives and measures it needs, as the search's local stage
evaluates it (the mean of 20). Prints seconds and the ratios to the shared part (to the worst
case's local step). The free-swinging objective adds one CRBA per pose, timed apart. Last,
the velocity capacity's analytic gradient against the central differences it replaced. Times are
of a shared machine: compare them with each other, not with another run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ftarm import fault_tolerance, load_arm
from ftarm.defaults import OBJECTIVES
from ftarm.search.objectives import FreeSwinging, get_objective


def _best_of(fn, repeat: int = 3) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--task", default="pose")
    parser.add_argument("--poses", type=int, default=4096)
    args = parser.parse_args()
    arm = load_arm(args.robot, task=args.task)
    Q = arm.sample(args.poses, seed=0)

    def shared() -> tuple[np.ndarray, object]:
        J = arm.jacobians(Q, method="compiled")
        return J, fault_tolerance(J, method="compiled")

    J, ft = shared()  # compile first
    base = _best_of(shared)
    print(f"{arm.name} {arm.task.name}, {args.poses} poses: Jacobians and locked measures "
          f"{base:.3f} s")  # fmt: skip
    q = Q[0]
    local_ref = None
    for name in OBJECTIVES:
        objective = get_objective(name, arm=arm)
        objective.values_at(Q[:8], J[:8], fault_tolerance(J[:8]))
        t = _best_of(lambda o=objective: o.values_at(Q, J, ft))
        start = time.perf_counter()
        for _ in range(20):
            Jq, dJq = arm.jacobian_derivatives(q)
            ftq = fault_tolerance(Jq, method="compiled")
            objective.values_and_gradients_at(q, Jq, dJq, ftq)
        step = (time.perf_counter() - start) / 20
        local_ref = local_ref or step
        ratio = step / local_ref
        print(f"{name:24s} global {t:7.3f} s ({t / base:5.2f} x shared)  "
              f"local step {step * 1e3:6.2f} ms ({ratio:5.1f} x worst-case)")  # fmt: skip
    free = FreeSwinging.for_arm(arm)
    crba = _best_of(lambda: free.inertias(Q))
    print(f"{'  of which CRBA':24s} global {crba:7.3f} s ({crba / base:5.2f} x shared)")
    _gradients(arm, q)


def _gradients(arm: object, q: np.ndarray) -> None:
    """The velocity capacity's gradient at one pose: analytic (the active facet's) against
    central differences along each dJ[j] (2n batched inradii), 200 times each."""
    from ftarm.measures.capacity import slowed_inradii, slowed_inradii_gradients

    capacity = get_objective("velocity-capacity", arm=arm)
    J, dJ = arm.jacobian_derivatives(q)  # type: ignore[attr-defined]
    block, dblock, v = capacity.physical(J), capacity.physical(dJ), capacity.limits
    n, h = J.shape[1], 1e-6
    steps = h * np.concatenate((dblock, -dblock))

    def central() -> np.ndarray:
        moved = slowed_inradii(block[None] + steps, v, 0.0)
        return ((moved[:n] - moved[n:]) / (2 * h)).T

    exact = _best_of(lambda: [slowed_inradii_gradients(block, dblock, v, 0.0) for _ in range(200)])
    differences = _best_of(lambda: [central() for _ in range(200)])
    error = np.max(np.abs(slowed_inradii_gradients(block, dblock, v, 0.0)[1] - central()))
    print(f"velocity-capacity gradient: analytic {exact / 200 * 1e3:.3f} ms, central "
          f"differences {differences / 200 * 1e3:.3f} ms ({differences / exact:.1f} x); "
          f"largest difference {error:.1e} m/s per rad")  # fmt: skip


if __name__ == "__main__":
    main()
