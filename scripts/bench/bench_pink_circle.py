"""The README's circle followed by pink with and without ftarm's fault-tolerance task, at
several rates and limit margins: the smallest worst case along the path and the tracking.

Run: python scripts/bench/bench_pink_circle.py [--waypoints 100 200 201 400] [--floor 0.001]

The Panda from ``optimize_pose(panda, effort=1.0, seed=0)``'s best pose follows a 5 cm circle
in the xy plane from its tip, the orientation held, over 10 s
(:mod:`ftarm.integrations.circle`), with :func:`ftarm.integrations.pink.follow_path` (what
``ftarm plan --ik pink`` runs): plain (the minimum-norm motion), with the task (``task``), and
with the task and a :class:`~ftarm.integrations.pink.FaultToleranceBarrier` at ``--floor``
(``task+barrier``), once within the bare joint limits and once within ftarm's default limit
margins (``ftarm plan``'s, 0.1 rad from each Panda limit).
Each row gives the smallest worst case at the waypoints and measured densely (10 poses per
step, :func:`ftarm.integrations.circle.dense_worst_case`), the mean, the largest tip position
error [mm], and the ratio of the dense minimum to the plain motion's (the issue asks for at
least 2 with errors of at most 1 mm; the last column says whether the dense minimum is at or
above the barrier's floor). ``scripts/bench/bench_pink_crossings.py`` says why no motion that
follows the circle keeps the dense minimum away from 0. Needs ``ftarm[pink]``.
"""

from __future__ import annotations

import argparse


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--waypoints", type=int, nargs="+", default=[100, 200, 201, 400])
    parser.add_argument("--floor", type=float, default=0.001)
    args = parser.parse_args(argv)

    import ftarm
    from ftarm.arm.ik import tip_errors
    from ftarm.cell.constraints import Constraints, resolve
    from ftarm.integrations.circle import BEST_POSE, dense_worst_case, readme_circle
    from ftarm.integrations.pink import follow_path

    arm = ftarm.load_arm("panda")
    margins = resolve(arm, Constraints())  # the default: what `ftarm plan` keeps
    limits = {"bare": None, "margins": (margins.lower, margins.upper)}
    kinds = {"plain": {"cost": None}, "task": {}, "task+barrier": {"floor": args.floor}}
    print(
        "waypoints limits   motion        min worst  dense min  mean worst  max error [mm]  "
        "dense ratio  floor"
    )
    for n in args.waypoints:
        path = readme_circle(arm, n)
        for label, bounds in limits.items():
            plain = None
            for kind, options in kinds.items():
                Q = follow_path(arm, path, BEST_POSE, bounds=bounds, **options)  # type: ignore[arg-type]
                _, error, _ = tip_errors(arm, path.goals, Q)
                worst = ftarm.fault_tolerance(arm.jacobians(Q, method="direct")).worst_case
                dense = float(dense_worst_case(arm, Q).min())
                plain = dense if plain is None else plain
                held = "held" if dense >= args.floor else "below"
                print(
                    f"{n:9d} {label:8s} {kind:13s} {float(worst.min()):9.5f}  {dense:9.6f}  "
                    f"{float(worst.mean()):10.4f}  {1000 * float(error.max()):14.3f}  "
                    f"{dense / plain:11.1f}  {held}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
