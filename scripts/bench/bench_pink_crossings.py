"""Why no motion that follows the README's circle keeps its worst case away from 0 near t = 2.07 s
and t = 7.49 s: the stretch of self-motion the arm can be on closes there.

Run: python scripts/bench/bench_pink_crossings.py [--window 1.96 2.09] [--window 7.36 7.50]
[--margins] [--plane xy] [--waypoints 200] [--dt 0.004] [--arc 0.002]

For a 7-joint arm with a 6-row task the self-motion at a pose is one direction ``n``, and by
Cramer's rule its component ``n_f`` is (up to a common factor) the determinant of the Jacobian
with joint f locked: the worst case is 0 exactly where some joint takes no part in the
self-motion. At a time t the poses that put the tip on the circle form a loop (the self-motion
manifold); the points where one of those seven determinants changes sign cut it into stretches,
and a motion that keeps its worst case above 0 can never leave the stretch it is on (it would
cross one of those points) nor a joint limit.

With ``--margins`` the limits are ftarm's default limit margins (``ftarm plan``'s, 0.1 rad from
each Panda limit), for the plain motion too; ``--plane`` turns the circle into another plane
(:func:`ftarm.integrations.circle.start_circle`, the same start).

From the plain motion's pose at the window's start (pink's minimum-norm motion at
``--waypoints``, :func:`ftarm.integrations.pink.follow_path` without the task), it walks that
stretch both ways along the self-motion, prints the largest worst case on it and what ends it
each way [rad of arc from the pose], then moves on in time by ``--dt`` from the stretch's best
pose (Newton's method onto the moving tip goal; when that pose has left the limits, the nearest
pose of the stretch within them) until the stretch closes: two of its ends (determinants of two
different joints, or a determinant and a joint limit) meet, so every motion that was on it
passes through a worst case of 0 there, whatever it does (at any rate, with any task). The
largest worst case on the stretch bounds, at each time, what any motion on it can have: its
smallest value over a window bounds the smallest worst case any such motion keeps, and any
barrier floor. Needs ``ftarm[pink]``.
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
    parser.add_argument(
        "--margins",
        action="store_true",
        help="within ftarm's default limit margins (the plain motion too), not the bare limits",
    )
    parser.add_argument("--waypoints", type=int, default=200, help="the plain motion's rate")
    parser.add_argument(
        "--plane", default="xy", help="the circle's plane (xy: the README's; start_circle)"
    )
    args = parser.parse_args(argv)
    windows = args.window or [[1.96, 2.09], [7.36, 7.50]]

    import pinocchio as pin

    import ftarm
    from ftarm.integrations.circle import BEST_POSE, start_circle
    from ftarm.integrations.pink import follow_path

    arm = ftarm.load_arm("panda")
    path = start_circle(arm, args.plane, args.waypoints)
    lower, upper = arm.kin.lower, arm.kin.upper
    if args.margins:
        from ftarm.cell.constraints import Constraints, resolve

        margins = resolve(arm, Constraints())  # what `ftarm plan` keeps
        lower, upper = margins.lower, margins.upper
    plain = follow_path(arm, path, BEST_POSE, cost=None, bounds=(lower, upper))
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

    def beyond(x: Any) -> Any:
        """The joints (1-based) outside the limits at x."""
        return np.flatnonzero((x < lower) | (x > upper)) + 1

    def walk(q: Any, target: Any, sign: float) -> Any:
        """Poses along the self-motion from q, one arc step apart, one way."""
        x, previous = q, None
        while True:
            n = np.linalg.svd(arm.spatial_jacobian(x))[2][-1]
            if previous is None:
                n = sign * n * np.sign(n[np.argmax(np.abs(n))])
            elif n @ previous < 0:
                n = -n
            previous = n
            x = onto(x + args.arc * n, target)
            yield x

    def inside(q: Any, target: Any, pattern: Any) -> Any:
        """A pose of q's stretch within the limits (q itself if it is), or None."""
        if not len(beyond(q)):
            return q
        for sign in (1.0, -1.0):
            for _, x in zip(range(500), walk(q, target, sign), strict=False):
                if np.any(signs(x) != pattern):
                    break
                if not len(beyond(x)):
                    return x
        return None

    def stretch(q: Any, target: Any, pattern: Any) -> tuple[float, Any, list[str]]:
        """The stretch's largest worst case, its pose, and what ends it each way."""
        best, best_q, ends = worst(q), q, []
        for sign in (1.0, -1.0):
            for i, x in zip(range(5000), walk(q, target, sign), strict=False):
                if len(beyond(x)):
                    ends.append(f"joint {beyond(x)[0]}'s limit at {sign * i * args.arc:+.3f}")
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
            q = inside(q, target, pattern)
            if q is None:
                print(f"{t:8.3f}  the stretch has closed: no pose on it within the limits")
                break
            mine = worst(onto(plain[k - 1] + (plain[k] - plain[k - 1]) * share, target))
            best, q, ends = stretch(q, target, pattern)
            print(f"{t:8.3f}  {mine:18.5f}  {best:28.5f}  {', '.join(ends)}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
