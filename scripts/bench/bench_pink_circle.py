"""The README's circle followed by pink with and without ftarm's fault-tolerance task, at
several rates and limit margins: the smallest worst case along the path and the tracking.

Run: python scripts/bench/bench_pink_circle.py [--waypoints 100 200 201 400] [--floor 0.001]
[--crossings 2.07 7.49] [--window 0.2] [--plane xy] [--cost 0.01]

The Panda from ``optimize_pose(panda, effort=1.0, seed=0)``'s best pose follows a 5 cm circle
in the xy plane from its tip, the orientation held, over 10 s (:mod:`ftarm.integrations.circle`;
``--plane xz`` or ``yz`` turns it into another plane,
:func:`~ftarm.integrations.circle.start_circle`), with
:func:`ftarm.integrations.pink.follow_path` (what ``ftarm plan --ik pink`` runs): plain (the
minimum-norm motion), with the task (``task``, of cost ``--cost``, by default
:data:`~ftarm.integrations.pink.FAULT_TOLERANCE_COST`), and
with the task and a :class:`~ftarm.integrations.pink.FaultToleranceBarrier` at ``--floor``
(``task+barrier``), once within the bare joint limits and once within ftarm's default limit
margins (``ftarm plan``'s, 0.1 rad from each Panda limit).
Each row gives the smallest worst case at the waypoints and measured densely (10 poses per step,
:func:`ftarm.integrations.circle.dense_worst_case`), the mean, the largest tip position error
[mm], the ratio of the dense minimum to the plain motion's, the dense minimum outside the two
crossings (``--crossings``, each ``--window`` seconds either side) and its ratio (the issue asks
for at least 2 with errors of at most 1 mm), whether the dense minimum is at or above the
barrier's floor, when the minimum outside the crossings falls, how far the motion is from the
plain one there (joint space, at the nearest waypoint) and which joints sit on a bound (within
1e-4 rad), first and last. ``scripts/bench/bench_pink_crossings.py`` says why no motion that
follows the circle keeps the dense minimum away from 0 at the crossings: the stretch of
self-motion the arm is on closes at 2.07 s and 7.49 s, and its largest worst case is below 0.01
from 2.02 s and from 7.36 s. Needs ``ftarm[pink]``.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np


def where(values: Any, path: Any, value: float) -> float:
    """The time [s] of the first dense sample equal to ``value`` (the dense values of
    ``dense_worst_case``, evenly spread over the path's time)."""
    t = np.linspace(float(path.time[0]), float(path.time[-1]), len(values))
    return float(t[int(np.flatnonzero(values == value)[0])])


def on_bound(Q: Any, path: Any, bounds: Any) -> str:
    """Each joint that sits within 1e-4 rad of one of ``bounds`` at some waypoint, with the
    first and the last such time [s]."""
    lower, upper = bounds
    near = (Q - lower < 1e-4) | (upper - Q < 1e-4)
    spans = [
        f"j{j + 1} {path.time[np.flatnonzero(near[:, j])[0]]:.2f}-"
        f"{path.time[np.flatnonzero(near[:, j])[-1]]:.2f}"
        for j in range(Q.shape[1])
        if near[:, j].any()
    ]
    return ", ".join(spans) or "-"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--waypoints", type=int, nargs="+", default=[100, 200, 201, 400])
    parser.add_argument("--floor", type=float, default=0.001)
    parser.add_argument("--crossings", type=float, nargs="*", default=[2.07, 7.49])
    parser.add_argument("--window", type=float, default=0.2, help="[s] either side")
    parser.add_argument("--plane", default="xy", help="the circle's plane (xy: the README's)")
    parser.add_argument("--cost", type=float, default=None, help="the task's cost")
    args = parser.parse_args(argv)

    import ftarm
    from ftarm.arm.ik import tip_errors
    from ftarm.cell.constraints import Constraints, resolve
    from ftarm.integrations.circle import BEST_POSE, dense_worst_case, outside, start_circle
    from ftarm.integrations.pink import FAULT_TOLERANCE_COST, follow_path

    arm = ftarm.load_arm("panda")
    default = (arm.kin.lower, arm.kin.upper)
    margins = resolve(arm, Constraints())  # the default: what `ftarm plan` keeps
    limits = {"bare": None, "margins": (margins.lower, margins.upper)}
    cost = FAULT_TOLERANCE_COST if args.cost is None else args.cost
    kinds = {
        "plain": {"cost": None},
        "task": {"cost": cost},
        "task+barrier": {"cost": cost, "floor": args.floor},
    }
    print(
        "waypoints limits   motion        min worst  dense min  mean worst  max error [mm]  "
        "dense ratio  outside  ratio  floor  at [s]  off plain [rad]  on a bound [s]"
    )
    for n in args.waypoints:
        path = start_circle(arm, args.plane, n)
        for label, bounds in limits.items():
            plain: tuple[float, float] | None = None
            plain_Q = None
            for kind, options in kinds.items():
                Q = follow_path(arm, path, BEST_POSE, bounds=bounds, **options)  # type: ignore[arg-type]
                _, error, _ = tip_errors(arm, path.goals, Q)
                worst = ftarm.fault_tolerance(arm.jacobians(Q, method="direct")).worst_case
                values = dense_worst_case(arm, Q)
                dense = float(values.min())
                away = float(outside(values, path, args.crossings, args.window).min())
                plain = (dense, away) if plain is None else plain
                plain_Q = Q if plain_Q is None else plain_Q
                held = "held" if dense >= args.floor else "below"
                at = where(values, path, away)
                k = int(np.argmin(np.abs(path.time - at)))
                off = float(np.linalg.norm(Q[k] - plain_Q[k]))
                print(
                    f"{n:9d} {label:8s} {kind:13s} {float(worst.min()):9.5f}  {dense:9.6f}  "
                    f"{float(worst.mean()):10.4f}  {1000 * float(error.max()):14.3f}  "
                    f"{dense / plain[0]:11.1f}  {away:7.5f}  {away / plain[1]:5.1f}  {held:5s}  "
                    f"{at:6.2f}  {off:15.4f}  {on_bound(Q, path, bounds or default)}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
