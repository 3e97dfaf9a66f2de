"""Benchmark of ``ftarm plan --recoverability`` on the README's circle, side by side in one run.

Run: python scripts/bench/bench_plan.py [--rounds N] [--bound]

1. ``ftarm plan panda --path circle --size 0.05 --json`` and the same with
   ``--recoverability``, each in a fresh process, interleaved ``--rounds`` times: wall and CPU
   seconds (the child's user + system time), the load average before and after, and the
   recoverable (joint, time) failures of the minimum-norm, the planned and the recoverability
   motion (all three from the same start: the command's best pose).
2. With ``--bound``: an independent upper bound on the circle. At each failure time, the
   self-motion through the minimum-norm motion's pose is traced (steps of 0.05 rad along the
   null space of J, each put back on the waypoint, both ways until a bound or the IK stops
   it), and every second pose is scored as the failure injection scores it: with each joint
   locked there, do the others finish the path within the tolerances, clear of the cell? The
   best count at each time, summed, bounds what any motion on that part of the self-motion
   can reach, continuous or not (up to the poses between the sampled ones).

The machine is shared: compare the ratios of one run.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

COMMAND = ["plan", "panda", "--path", "circle", "--size", "0.05", "--json"]


def _run(extra: list[str]) -> tuple[dict, float, float]:
    """One fresh ``ftarm plan`` process: (its JSON, wall s, CPU s)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "ftarm", *COMMAND, *extra], capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(done.stderr)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return json.loads(done.stdout), wall, cpu


def _count(motion: dict) -> str:
    rec = np.array(motion["recovery"]["recoverable"])
    return f"{int(rec.sum())} of {rec.size} ({100 * rec.mean():.1f} %)"


def bound(d: dict) -> tuple[list[int], int]:
    """Item 2: the best count at each failure time over the traced self-motion, and its sum."""
    import pinocchio as pin

    from ftarm.arm.arm import load_arm
    from ftarm.arm.ik import solve_ik, tip_errors
    from ftarm.cell.constraints import resolve
    from ftarm.failure.plan import PlanSettings, circle_path, failure_waypoints, recover

    arm = load_arm("panda")
    q0 = np.array(d["start_q"])
    R, p = arm.tip_pose(q0)
    path = circle_path(arm, p - [0.05, 0, 0], 0.05, orientation=pin.rpy.matrixToRpy(R))
    active = resolve(arm, None)
    bounds = (active.lower, active.upper)
    settings = PlanSettings()
    Q = np.array(d["minimum_norm"]["q"])
    index = failure_waypoints(len(path.time), settings.failure_times)
    best = []
    for k in index:
        poses = _trace(arm, path.goals.take([int(k)]), Q[k], bounds, settings, solve_ik)[::2]
        joints = np.tile(np.arange(arm.n), len(poses))
        starts = np.repeat(poses, arm.n, axis=0)
        motions = recover(
            arm,
            path,
            np.repeat(starts[:, None], len(path.time), axis=1),
            joints,
            np.full(len(joints), k),
            settings=settings,
            bounds=bounds,
            give_up=True,
        )
        rest = path.goals.take(np.arange(k + 1, len(path.time)))
        ok = np.zeros(len(joints), dtype=bool)
        for i, m in enumerate(motions):
            _, ep, eo = tip_errors(arm, rest, m[k + 1 :])
            ok[i] = ep.max() <= settings.recovery_tolerance and (
                eo.max() <= settings.recovery_orientation_tolerance
            )
            ok[i] = ok[i] and all(active.passes(q) for q in m[k + 1 :])
        ok = ok.reshape(len(poses), arm.n)
        best.append(int(ok.sum(axis=1).max()))
    return best, sum(best)


def _trace(arm, goal, q, bounds, settings, solve_ik):  # type: ignore[no-untyped-def]
    """Poses along the self-motion through ``q`` (a 1-D null space), both ways."""
    out = [q]
    for sign in (1.0, -1.0):
        cur, prev = q.copy(), None
        for _ in range(200):
            v = np.linalg.svd(arm.jacobian(cur))[2][-1]
            if prev is None:
                v = sign * v * np.sign(v[np.argmax(abs(v))])
            elif v @ prev < 0:
                v = -v
            prev = v
            step = np.clip(cur + 0.05 * v, *bounds)
            sol = solve_ik(arm, goal, step[None], settings=settings.ik, bounds=bounds)
            if not sol.solved[0] or np.linalg.norm(sol.q[0] - cur) < 0.0125:
                break
            cur = sol.q[0]
            if len(out) > 5 and np.linalg.norm(cur - q) < 0.025:
                break
            out.append(cur)
    return np.array(out)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=1, help="Interleaved rounds of item 1.")
    parser.add_argument("--bound", action="store_true", help="Also item 2 (a few minutes).")
    args = parser.parse_args()
    print(f"load average before: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    walls: dict[str, list[float]] = {"plain": [], "recoverability": []}
    cpus: dict[str, list[float]] = {"plain": [], "recoverability": []}
    d = {}
    for _ in range(args.rounds):
        for key, extra in (("plain", []), ("recoverability", ["--recoverability"])):
            d[key], wall, cpu = _run(extra)
            walls[key].append(wall)
            cpus[key].append(cpu)
    print(f"load average after: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    plain, rec = d["plain"], d["recoverability"]
    same = plain["start_q"] == rec["start_q"]
    print(f"ftarm {' '.join(COMMAND)} [--recoverability]; the same start pose: {same}")
    for label, key in (("minimum norm", "minimum_norm"), ("planned", "planned")):
        print(f"  {label:15s} recoverable {_count(rec[key])}")
    print(f"  {'recoverability':15s} recoverable {_count(rec['recoverability'])}")
    print(f"  search: {json.dumps(rec['recoverability']['search'])}")
    w0, w1 = min(walls["plain"]), min(walls["recoverability"])
    c0, c1 = min(cpus["plain"]), min(cpus["recoverability"])
    print(
        f"seconds (best of {args.rounds}): without --recoverability {w0:.1f} wall, {c0:.1f} CPU; "
        f"with it {w1:.1f} wall, {c1:.1f} CPU; ratio {w1 / w0:.2f} wall, {c1 / c0:.2f} CPU"
    )
    if args.bound:
        t0 = time.perf_counter()
        per_time, total = bound(rec)
        n = len(rec["joint_names"]) * len(per_time)
        print(
            f"bound over the traced self-motion: {total} of {n} "
            f"({100 * total / n:.1f} %), per failure time {per_time}; "
            f"{time.perf_counter() - t0:.0f} s"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
