"""Why no motion that follows the README's circle keeps its worst case away from 0 near t = 2.07 s
and t = 7.49 s: the stretch of self-motion the arm can be on closes there.

Run: python scripts/bench/bench_pink_crossings.py [--window 1.96 2.09] [--window 7.36 7.50]

For a 7-joint arm with a 6-row task the self-motion at a pose is one direction ``n``, and by
Cramer's rule its component ``n_f`` is (up to a common factor) the determinant of the Jacobian
with joint f locked: the worst case is 0 exactly where some joint takes no part in the
self-motion. At a time t the poses that put the tip on the circle form a loop (the self-motion
manifold); the points where one of those seven determinants changes sign cut it into stretches,
and a motion that keeps its worst case above 0 can never leave the stretch it is on (it would
cross one of those points) nor a joint limit.

From the plain motion's pose at the window's start (pink's minimum-norm motion at 200 waypoints,
:func:`ftarm.integrations.pink.follow_path` without the task), this script walks that stretch
both ways along the self-motion, prints its length [rad of arc] and the largest worst case on
it, then moves on in time by ``--dt`` from the stretch's best pose (Newton's method onto the
moving tip goal) until the stretch closes: two of its ends, determinants of two different
joints, meet, so every motion that was on it passes through a worst case of 0 there, whatever
it does (at any rate, with any task). The largest worst case on the stretch just before it
closes bounds what any such motion, and any barrier floor, can keep. Needs ``ftarm[pink]``.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--window",
        type=float,
        nargs=2,
        action="append",
        metavar=("START", "END"),
        help="a time window [s] (default: 1.96 2.09 and 7.36 7.50)",
    )
    parser.add_argument("--dt", type=float, default=0.004, help="time step [s]")
    parser.add_argument("--arc", type=float, default=0.002, help="arc step [rad]")
    args = parser.parse_args(argv)
    windows = args.window or [[1.96, 2.09], [7.36, 7.50]]

    import pinocchio as pin

    import ftarm
    from ftarm.integrations.circle import BEST_POSE, readme_circle
    from ftarm.integrations.pink import follow_path

    arm = ftarm.load_arm("panda")
    path = readme_circle(arm, 200)
    plain = follow_path(arm, path, BEST_POSE, cost=None)
    lower, upper = arm.kin.lower, arm.kin.upper
    times, values = path.time, path.goals.values

    def goal(t: float) -> Any:
        k = min(int(np.searchsorted(times, t)), len(times) - 1)
        share = (t - times[k - 1]) / (times[k] - times[k - 1])
        return values[k - 1] + (values[k] - values[k - 1]) * share, k, share

    def onto(q: Any, target: Any) -> Any:
        rotation = pin.rpy.rpyToMatrix(*target[3:])
        for _ in range(30):
            R, p = arm.tip_pose(q)
            e = np.concatenate([target[:3] - p, pin.log3(rotation @ R.T)])
            if float(np.linalg.norm(e)) < 1e-11:
                break
            q = q + np.linalg.pinv(arm.spatial_jacobian(q)) @ e
        return q

    def signs(q: Any) -> Any:
        J = arm.jacobian(q)
        return np.sign([np.linalg.det(np.delete(J, f, axis=1)) for f in range(arm.n)])

    def worst(q: Any) -> float:
        return float(ftarm.fault_tolerance(arm.jacobian(q)).worst_case)

    def stretch(q: Any, target: Any, pattern: Any) -> tuple[float, Any, list[str]]:
        """The stretch's largest worst case, its pose, and what ends it each way."""
        best, best_q, ends = worst(q), q, []
        for sign in (1.0, -1.0):
            x, previous = q, None
            for i in range(5000):
                n = np.linalg.svd(arm.spatial_jacobian(x))[2][-1]
                if previous is None:
                    n = sign * n * np.sign(n[np.argmax(np.abs(n))])
                elif n @ previous < 0:
                    n = -n
                previous = n
                x = onto(x + args.arc * n, target)
                if np.any(x < lower) or np.any(x > upper):
                    ends.append(f"a joint limit at {sign * i * args.arc:+.3f}")
                    break
                changed = np.flatnonzero(signs(x) != pattern)
                if len(changed):
                    ends.append(f"joint {changed[0] + 1} at {sign * i * args.arc:+.3f}")
                    break
                w = worst(x)
                if w > best:
                    best, best_q = w, x
        return best, best_q, ends

    print("time [s]  plain's worst case  stretch's largest worst case  ends [rad of arc]")
    for start, end in windows:
        target, k, share = goal(start)
        q = onto(plain[k - 1] + (plain[k] - plain[k - 1]) * share, target)
        pattern = signs(q)
        for t in np.arange(start, end + 1e-9, args.dt):
            target, k, share = goal(float(t))
            q = onto(q, target)
            if np.any(signs(q) != pattern):
                print(f"{t:8.3f}  the stretch has closed: no pose on it reaches this goal")
                break
            mine = worst(onto(plain[k - 1] + (plain[k] - plain[k - 1]) * share, target))
            best, q, ends = stretch(q, target, pattern)
            print(f"{t:8.3f}  {mine:18.5f}  {best:28.5f}  {', '.join(ends)}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
