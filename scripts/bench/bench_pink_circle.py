"""The README's circle followed by pink with and without ftarm's fault-tolerance task, at
several rates and limit margins: the smallest worst case along the path and the tracking.

Run: python scripts/bench/bench_pink_circle.py [--waypoints 100 200 201 400] [--floor 0.001]

The Panda from ``optimize_pose(panda, effort=1.0, seed=0)``'s best pose follows a 5 cm circle
in the xy plane from its tip, the orientation held, over 10 s, with
:func:`ftarm.integrations.pink.follow_path` (what ``ftarm plan --ik pink`` runs): plain (the
minimum-norm motion), with the task (``task``), and with the task and a
:class:`~ftarm.integrations.pink.FaultToleranceBarrier` at ``--floor`` (``task+barrier``), once
within the bare joint limits and once within ftarm's default limit margins (``ftarm plan``'s,
0.1 rad from each Panda limit).
Each row gives the smallest and the mean worst case over the waypoints, the largest tip
position error [mm], and the ratio of the task's smallest worst case to the plain one's (the
issue asks for at least 2 with errors of at most 1 mm). Needs ``ftarm[pink]``.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

#: ``optimize_pose(load_arm("panda"), effort=1.0, seed=0).q`` (tests/integrations/ik_circle.py).
BEST = np.array(
    [
        0.09481633546484411,
        -0.9737820402344377,
        1.1755666050035822,
        -2.6534708904459867,
        -2.1016615210974954,
        3.0196273693641946,
        0.6668073793057352,
    ]
)


def circle(arm: Any, waypoints: int) -> Any:
    """The README's circle: 5 cm in the xy plane from the best pose's tip, its orientation held,
    over 10 s."""
    import pinocchio as pin

    from ftarm.failure.plan import circle_path

    R, p = arm.tip_pose(BEST)
    centre = p - np.array([0.05, 0.0, 0.0])
    rpy = pin.rpy.matrixToRpy(R)
    return circle_path(arm, centre, 0.05, orientation=rpy, waypoints=waypoints, duration=10.0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--waypoints", type=int, nargs="+", default=[100, 200, 201, 400])
    parser.add_argument("--floor", type=float, default=0.001)
    args = parser.parse_args(argv)

    import ftarm
    from ftarm.arm.ik import tip_errors
    from ftarm.cell.constraints import Constraints, resolve
    from ftarm.integrations.pink import follow_path

    arm = ftarm.load_arm("panda")
    margins = resolve(arm, Constraints())  # the default: what `ftarm plan` keeps
    limits = {"bare": None, "margins": (margins.lower, margins.upper)}
    kinds = {"plain": {"cost": None}, "task": {}, "task+barrier": {"floor": args.floor}}
    print("waypoints limits   motion        min worst  mean worst  max error [mm]  ratio")
    for n in args.waypoints:
        path = circle(arm, n)
        for label, bounds in limits.items():
            plain = None
            for kind, options in kinds.items():
                Q = follow_path(arm, path, BEST, bounds=bounds, **options)  # type: ignore[arg-type]
                _, error, _ = tip_errors(arm, path.goals, Q)
                worst = ftarm.fault_tolerance(arm.jacobians(Q, method="direct")).worst_case
                low = float(worst.min())
                plain = low if plain is None else plain
                print(
                    f"{n:9d} {label:8s} {kind:13s} {low:9.5f}  {float(worst.mean()):10.4f}  "
                    f"{1000 * float(error.max()):14.3f}  {low / plain:5.1f}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
