"""Benchmark of reach after a lock and of plan (the README's figures), side by side in one run.

Run: python scripts/bench/bench_reach.py [--skip-verdicts] [--skip-region] [--skip-plain]
                                         [--skip-plan] [--skip-path] [--figures docs/img]

1. Verdicts per second: ``reach_targets`` on the 5 cm cell centres of the region
   0.3:0.6,-0.15:0.15,0.2:0.5 (216 targets) for the Panda's position task, every joint locked
   at 12 angles with 5 bisections, without collisions and with the default cell (the table,
   10 mm clearance, limit margins). A verdict is one (target, joint, lock angle).
2. Against the plain way (one ``scipy.optimize.least_squares`` call per start, Pinocchio
   kinematics), on the same first targets and the same grid angles (no bisection), the same
   Sobol starts and tolerance, no collisions: grid verdicts per second of both, interleaved,
   best of three. They must agree on the verdicts they share.
3. ``ftarm reach panda --region 0.3:0.6,-0.15:0.15,0.2:0.5 --cell-size 0.05`` end to end in a
   fresh process (its default cell), wall and CPU seconds.
4. ``ftarm plan panda --path circle --size 0.05``: both motions and the failure injection,
   from the best pose.
5. Measure and choose: the planned motion (gradient projection with a line search, one
   waypoint at a time) against a whole-path optimisation from the same start: inverse
   kinematics of every waypoint from 64 Sobol starts, plus the poses of both motions, and the
   path through them that maximises the smallest worst case (dynamic programming over the
   waypoints, each joint moving at most 1.5 times the largest step of the two motions between
   waypoints, so that it stays one continuous motion). It says how many of the optimum's
   poses are sampled ones (not poses of the two motions), and how many sampled poses could
   be reached at all under the step bound.

With ``--figures DIR``, items 3 and 4 (the region with ``--lock-range panda_joint4=-2.5:-1.5``)
also write ``DIR/reach_panda.png`` and ``DIR/plan_panda.png``, the README's figures.

The machine is shared: CPU seconds (``time.process_time``, or the child's user + system
time) are reported beside wall seconds; compare the ratios.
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

import ftarm
from ftarm.cell.constraints import UNCONSTRAINED
from ftarm.failure.reach import ReachSettings, reach_targets
from ftarm.workmap.grid import Grid

REGION = ((0.3, -0.15, 0.2), (0.6, 0.15, 0.5))
PLAIN_TARGETS = 6


def _timed(func, *args, **kwargs):  # type: ignore[no-untyped-def]
    wall, cpu = time.perf_counter(), time.process_time()
    out = func(*args, **kwargs)
    return out, time.perf_counter() - wall, time.process_time() - cpu


def _verdicts(result) -> int:  # type: ignore[no-untyped-def]
    return sum(len(j.angles) for t in result.targets for j in t.joints)


def plain_reach(arm, targets, angles, starts: int, tol: float):  # type: ignore[no-untyped-def]
    """One scipy least-squares call per (target, joint, angle, start), stopping at the first
    that reaches the target: the verdicts, one array per (target, joint) at the angles
    ``angles[t][joint]`` (ftarm's own, so that both decide the same questions)."""
    from scipy.optimize import least_squares

    from ftarm.arm.arm import SobolPoints
    from ftarm.failure.reach import lock_ranges

    lo, hi = arm.kin.lower, arm.kin.upper
    S = SobolPoints(arm.n, 0).draw(starts, lo, hi)
    out = [
        [np.zeros(len(angles[t][j]), dtype=bool) for j in range(arm.n)] for t in range(len(targets))
    ]
    for t, x in enumerate(targets):
        for r in lock_ranges(arm):
            free = [j for j in range(arm.n) if j != r.joint]
            for k, theta in enumerate(angles[t][r.joint]):
                for q0 in S:
                    q = q0.copy()
                    q[r.joint] = theta

                    def residual(v, q=q, free=free, x=x):  # type: ignore[no-untyped-def]
                        q[free] = v
                        return arm.tip_pose(q)[1] - x

                    def jac(v, q=q, free=free):  # type: ignore[no-untyped-def]
                        q[free] = v
                        return arm.spatial_jacobian(q)[:3][:, free]

                    sol = least_squares(
                        residual, q0[free], jac=jac, bounds=(lo[free], hi[free]), xtol=1e-12
                    )
                    if np.linalg.norm(sol.fun) <= tol:
                        out[t][r.joint][k] = True
                        break
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-verdicts", action="store_true", help="Skip item 1.")
    parser.add_argument("--skip-region", action="store_true", help="Skip item 3.")
    parser.add_argument("--skip-plain", action="store_true", help="Skip item 2.")
    parser.add_argument("--skip-plan", action="store_true", help="Skip item 4.")
    parser.add_argument("--skip-path", action="store_true", help="Skip item 5.")
    parser.add_argument("--figures", help="Write the README's two figures into this folder.")
    args = parser.parse_args()
    arm = ftarm.load_arm("panda", task="position")
    grid = Grid.over(list(zip(*REGION, strict=True)), 0.05)
    targets = grid.centres()
    reach_targets(arm, targets[:2], constraints=UNCONSTRAINED)  # compile / load the kernels

    verdict_runs = (
        () if args.skip_verdicts else (("no collisions", UNCONSTRAINED), ("default cell", None))
    )
    for label, constraints in verdict_runs:
        result, wall, cpu = _timed(reach_targets, arm, targets, constraints=constraints)
        v = _verdicts(result)
        grid_v = len(targets) * arm.n * result.settings.angles
        print(
            f"1. reach, {len(targets)} targets x {arm.n} joints, {label}: {v} verdicts "
            f"({grid_v} on the grid) in {wall:.1f} s wall, {cpu:.1f} s CPU: "
            f"{v / wall:,.0f} verdicts/s ({grid_v / wall:,.0f} grid verdicts/s; "
            f"{v / cpu:,.0f} per CPU s); tolerant share {result.tolerant_share:.3f}, "
            f"strands most: {result.strands_most}, {result.ik_runs} IK runs"
        )

    if not args.skip_plain:
        sub = targets[:PLAIN_TARGETS]
        cfg = ReachSettings(bisections=0)
        best_f, best_p = np.inf, np.inf
        for _ in range(3):
            fast, wall, _ = _timed(reach_targets, arm, sub, settings=cfg, constraints=UNCONSTRAINED)
            best_f = min(best_f, wall)
            asked = [[j.angles for j in t.joints] for t in fast.targets]
            plain, wall, _ = _timed(plain_reach, arm, sub, asked, cfg.starts, 1e-4)
            best_p = min(best_p, wall)
        ours = np.concatenate([j.reachable for t in fast.targets for j in t.joints])
        theirs = np.concatenate([v for row in plain for v in row])
        agree = float(np.mean(ours == theirs))
        v = len(ours)
        print(
            f"2. the same {len(sub)} targets x {arm.n} joints at ftarm's {v} lock angles, no "
            f"bisection: ftarm {v / best_f:,.0f} verdicts/s, one scipy call per start "
            f"{v / best_p:,.0f} verdicts/s: {best_p / best_f:.1f}x faster; verdicts agree on "
            f"{100 * agree:.1f} %"
        )

    if not args.skip_region:
        cmd = [
            sys.executable,
            "-m",
            "ftarm",
            "reach",
            "panda",
            "--region",
            "0.3:0.6,-0.15:0.15,0.2:0.5",
            "--cell-size",
            "0.05",
            "--json",
        ]
        for extra in ([], ["--no-collisions"]):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            done = subprocess.run(
                cmd + extra, capture_output=True, text=True, check=True, env=dict(os.environ)
            )
            wall = time.perf_counter() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
            d = json.loads(done.stdout)
            print(
                f"3. ftarm reach panda --region 0.3:0.6,-0.15:0.15,0.2:0.5 --cell-size 0.05 "
                f"{' '.join(extra)}: {d['count']} targets in {wall:.1f} s wall, {cpu:.1f} s "
                f"CPU; tolerant share {d['tolerant_share']:.3f}, strands most "
                f"{d['strands_most']}"
            )

        if args.figures:
            _figure(
                [*cmd, "--lock-range", "panda_joint4=-2.5:-1.5"],
                "panda_reach.png",
                args.figures,
                "reach_panda.png",
            )

    if not args.skip_plan:
        cmd = [sys.executable, "-m", "ftarm", "plan", "panda", "--path", "circle", "--size"]
        t0 = time.perf_counter()
        done = subprocess.run([*cmd, "0.05", "--json"], capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
        d = json.loads(done.stdout)
        if args.figures:
            _figure([*cmd, "0.05", "--json"], "panda_plan.png", args.figures, "plan_panda.png")
        p, m = d["planned"], d["minimum_norm"]
        print(
            f"4. ftarm plan panda --path circle --size 0.05: {wall:.1f} s wall; worst case min "
            f"planned {p['worst_case_min']:.4f} vs minimum norm {m['worst_case_min']:.4f}, mean "
            f"{p['worst_case_mean']:.4f} vs {m['worst_case_mean']:.4f}; recoverable "
            f"{100 * p['recoverable_share']:.1f} % vs {100 * m['recoverable_share']:.1f} %"
        )

    if not args.skip_path:
        for task, size in (("pose", 0.05), ("position", 0.1)):
            g, m, dp, seconds, used = whole_path(task, size)
            print(
                f"5. panda {task} circle of {size:g} m, smallest (mean) worst case: planned "
                f"{g.min():.4f} ({g.mean():.4f}) in {seconds[0]:.1f} s, minimum norm "
                f"{m.min():.4f} ({m.mean():.4f}), whole-path optimum over the sampled poses "
                f"{dp.min():.4f} ({dp.mean():.4f}) in {seconds[1]:.1f} s; sampled poses on it: "
                f"{used[0]} of {len(dp)}, sampled poses reachable under the step bound: "
                f"{used[1]} of {used[2]}"
            )
    return 0


def _figure(cmd: list[str], name: str, folder: str, dest: str) -> None:
    """Rerun ``cmd`` with ``--out`` into a scratch folder and keep its figure."""
    import shutil
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([*cmd, "--out", tmp], capture_output=True, text=True, check=True)
        Path(folder).mkdir(parents=True, exist_ok=True)
        shutil.copyfile(Path(tmp) / name, Path(folder) / dest)
    print(f"   wrote {Path(folder) / dest}")


def whole_path(task: str, size: float, starts: int = 64):  # type: ignore[no-untyped-def]
    """The worst case along both motions and along the best continuous path through sampled
    inverse-kinematics solutions of every waypoint (item 5)."""
    import pinocchio as pin

    from ftarm.arm.arm import SobolPoints
    from ftarm.arm.ik import solve_ik
    from ftarm.cell.constraints import resolve
    from ftarm.failure.plan import PlanSettings, _follow, _worst_cases, circle_path
    from ftarm.measures.locked import fault_tolerance
    from ftarm.search.optimize import optimize_pose

    arm = ftarm.load_arm("panda", task=task)
    q0 = optimize_pose(arm, effort=1.0).q
    R, p = arm.tip_pose(q0)
    rpy = pin.rpy.matrixToRpy(R) if task == "pose" else None
    path = circle_path(arm, p - np.array([size, 0, 0]), size, orientation=rpy)
    active = resolve(arm, None)
    cfg = PlanSettings()
    t0 = time.perf_counter()
    G = _follow(arm, path, q0, cfg, active, True)
    t1 = time.perf_counter()
    M = _follow(arm, path, q0, cfg, active, False)
    N = len(path.time)
    t2 = time.perf_counter()
    S = SobolPoints(arm.n, 0).draw(starts, active.lower, active.upper)
    ks = np.repeat(np.arange(1, N), starts)
    sol = solve_ik(
        arm, path.goals.take(ks), np.tile(S, (N - 1, 1)), bounds=(active.lower, active.upper)
    )
    nodes = [[q0]] + [[G[k], M[k]] for k in range(1, N)]
    for i in np.flatnonzero(sol.solved):
        nodes[ks[i]].append(sol.q[i])
    layers = [np.array(n) for n in nodes]
    every = np.vstack(layers)
    w = np.asarray(
        fault_tolerance(arm.jacobians(every, method="compiled"), method="compiled").worst_case
    )
    ws = np.split(w, np.cumsum([len(n) for n in layers])[:-1])
    largest = max(float(np.abs(np.diff(Q, axis=0)).max()) for Q in (G, M))
    best, back = ws[0].copy(), []
    reachable = 0
    for k in range(1, N):
        step = np.abs(layers[k][:, None, :] - layers[k - 1][None, :, :]).max(axis=2)
        value = np.where(step <= 1.5 * largest, np.minimum(best[None, :], ws[k][:, None]), -1.0)
        back.append(np.argmax(value, axis=1))
        best = value[np.arange(len(layers[k])), back[-1]]
        reachable += int(np.sum(best[2:] > -1.0))
    i = int(np.argmax(best))
    chosen = [i]
    for k in range(N - 1, 0, -1):
        i = int(back[k - 1][i])
        chosen.append(i)
    order = chosen[::-1]
    P = np.array([layers[k][j] for k, j in enumerate(order)])
    sampled_on_path = sum(1 for k, j in enumerate(order) if k > 0 and j >= 2)
    sampled = sum(len(n) - 2 for n in layers[1:])
    t3 = time.perf_counter()
    return (
        _worst_cases(arm, G)[0],
        _worst_cases(arm, M)[0],
        _worst_cases(arm, P)[0],
        (t1 - t0, t3 - t2),
        (sampled_on_path, reachable, sampled),
    )


if __name__ == "__main__":
    raise SystemExit(main())
