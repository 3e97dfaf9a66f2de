"""Benchmark of the pose search (the README's numbers), side by side in one run.

Run: python scripts/bench/bench_optimize.py [--factor 100] [--cell-factor 10] [--skip-reference]
                                   [--only-scaling] [--only-structural]

1. The planar 3R with sqrt(3) : sqrt(3) : 1 links reaches efficiency 1 (objective index).
2. `ftarm optimize panda` with defaults (the constrained search: 10 mm clear of itself and of
   its table, 5 % limit margins) and `ftarm optimize panda --no-collisions`, end to end (each
   a subprocess, start-up included), one after the other: the constrained one in <= 10 s.
3. The unconstrained search with a effort `--factor` times larger: the default must be within
   0.5 %.
4. scipy's differential_evolution on the unconstrained objective and bounds, with scipy's
   defaults: ftarm must reach the same or a better value in at most a tenth of its time (the
   smallest effort of a ladder that does is reported). For information, also against
   differential_evolution vectorised over its population with ftarm's batched measures.
5. The constrained searches: `ftarm optimize panda --task pose|position --clearance 0.02
   --limit-margin 0.1 --json`, each end to end in <= 10 s, checked independently by
   scripts/verify/verify_clearance.py (whole URDF, BVH meshes, SRDF, table: none of ftarm's
   collision
   code), and within 0.5 % of the same constrained search with an effort `--cell-factor` times
   larger and of the best over three more seeds.
6. The default search (effort 3) on synthetic chains of n = 7, 12, 20 and 40 revolute joints
   (axes cycling z, y, x; 0.8 m of links; no collision geometry): its time must grow at most
   about linearly with n, n = 40 taking at most 8 times as long as n = 7, side by side in one
   run.
7. The S-R-S arm `srs_7r` (structurally intolerant to its elbow in the 6-D task):
   `ftarm optimize srs_7r` and `ftarm audit srs_7r`, end to end, must name joint4 with value
   exactly 0 (no search) in <= 10 s each; `ftarm optimize srs_7r --task position` still
   searches and finds a positive worst case.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import ftarm
from ftarm.cell.constraints import UNCONSTRAINED, Constraints
from ftarm.defaults import DEFAULT_EFFORT
from ftarm.search.optimize import optimize_pose

_VERIFY = str(Path(__file__).resolve().parents[1] / "verify" / "verify_clearance.py")


def _cli(*args: str) -> tuple[dict, float]:
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "ftarm", "optimize", *args, "--json"],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout), time.perf_counter() - t0


#: Joint counts of the synthetic chains, and the bar on the time at the largest over the first.
CHAINS = (7, 12, 20, 40)
SCALING_BAR = 8.0


def chain_urdf(n: int) -> str:
    """A synthetic n-joint revolute chain: axes cycling z, y, x, links of 0.8 / n m, every
    other joint offset 0.02 m sideways (so that no three axes meet), and a tip frame."""
    axes = ("0 0 1", "0 1 0", "1 0 0")
    step = 0.8 / n
    parts = ['<?xml version="1.0"?>', f'<robot name="chain{n}">', '  <link name="link0"/>']
    for i in range(n):
        parts += [
            f'  <joint name="joint{i + 1}" type="revolute">',
            f'    <parent link="link{i}"/>',
            f'    <child link="link{i + 1}"/>',
            f'    <origin xyz="{0.02 * (i % 2):g} 0 {0.05 if i == 0 else step:.6g}" rpy="0 0 0"/>',
            f'    <axis xyz="{axes[i % 3]}"/>',
            '    <limit lower="-2.6" upper="2.6" effort="1" velocity="1"/>',
            "  </joint>",
            f'  <link name="link{i + 1}"/>',
        ]
    parts += [
        '  <joint name="tip_joint" type="fixed">',
        f'    <parent link="link{n}"/>',
        '    <child link="tip"/>',
        f'    <origin xyz="0 0 {step:.6g}" rpy="0 0 0"/>',
        "  </joint>",
        '  <link name="tip"/>',
        "</robot>",
        "",
    ]
    return "\n".join(parts)


def scaling() -> bool:
    """Item 6: the default search on chains of n joints, in one run."""
    from ftarm.search.optimize import work_plan

    print(f"6. default search (effort {DEFAULT_EFFORT:g}, 6-D pose task) on synthetic chains:")
    print(
        f"   {'n':>3} {'samples':>8} {'local runs':>10} {'worst case':>11} {'seconds':>9} "
        f"{'cpu [s]':>8} {'x n=' + str(CHAINS[0]):>7}"
    )
    seconds = {}
    cpu = {}
    with tempfile.TemporaryDirectory() as folder:
        for n in CHAINS:
            path = Path(folder) / f"chain{n}.urdf"
            path.write_text(chain_urdf(n))
            arm = ftarm.load_arm(path, tip="tip")
            optimize_pose(arm, effort=0.01)  # compile and load every kernel first
            t0, c0 = time.perf_counter(), time.process_time()
            res = optimize_pose(arm)
            seconds[n] = time.perf_counter() - t0
            cpu[n] = time.process_time() - c0
            samples, runs = work_plan(DEFAULT_EFFORT, n)
            print(
                f"   {n:>3} {samples:>8} {runs:>10} {res.value:>11.6f} {seconds[n]:>9.2f} "
                f"{cpu[n]:>8.2f} {seconds[n] / seconds[CHAINS[0]]:>7.2f}"
            )
    first, last = CHAINS[0], CHAINS[-1]
    ratio = seconds[last] / seconds[first]
    passed = ratio <= SCALING_BAR
    print(
        f"   n = {last} takes {ratio:.2f}x the time of n = {first} "
        f"(bar: <= {SCALING_BAR:g}x) {'PASS' if passed else 'FAIL'}; "
        f"CPU time {cpu[last] / cpu[first]:.2f}x (on a shared machine, the steadier figure)"
    )
    return passed


def _ftarm(*args: str) -> tuple[dict, float]:
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "ftarm", *args, "--json"], check=True, capture_output=True, text=True
    )
    return json.loads(out.stdout), time.perf_counter() - t0


def structural() -> bool:
    """Item 7: the structural finding is reported at once, with value exactly 0."""
    print("7. srs_7r, end to end (the elbow joint4 is structurally intolerant in the pose task):")
    ok = True
    for command in (("optimize", "srs_7r"), ("audit", "srs_7r")):
        payload, seconds = _ftarm(*command)
        value = payload["value"] if command[0] == "optimize" else payload["worst_case"]
        named = payload["structurally_intolerant"] == ["joint4"]
        passed = named and value == 0.0 and seconds <= 10
        if command[0] == "optimize":
            passed &= payload["convergence"]["status"] == -1
        print(
            f"   ftarm {' '.join(command)}: structurally intolerant "
            f"{payload['structurally_intolerant']}, value {value!r}, {seconds:.2f} s "
            f"(bar: joint4, exactly 0, <= 10 s) {'PASS' if passed else 'FAIL'}"
        )
        ok &= passed
    payload, seconds = _ftarm("optimize", "srs_7r", "--task", "position")
    passed = payload["structurally_intolerant"] == [] and payload["value"] > 0.1
    print(
        f"   ftarm optimize srs_7r --task position: worst case {payload['value']:.6f} in "
        f"{seconds:.2f} s ({payload['convergence']['local_runs']} local runs; bar: searched, "
        f"> 0.1) {'PASS' if passed else 'FAIL'}"
    )
    return ok and passed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--factor", type=float, default=100.0, help="Reference effort factor.")
    parser.add_argument(
        "--cell-factor", type=float, default=10.0, help="Constrained reference effort factor."
    )
    parser.add_argument("--skip-reference", action="store_true", help="Skip the long runs.")
    parser.add_argument("--only-scaling", action="store_true", help="Run item 6 only.")
    parser.add_argument("--only-structural", action="store_true", help="Run item 7 only.")
    args = parser.parse_args()
    if args.only_structural:
        ok = structural()
        print("all bars met" if ok else "SOME BARS MISSED")
        return 0 if ok else 1
    if args.only_scaling:
        ok = scaling()
        print("all bars met" if ok else "SOME BARS MISSED")
        return 0 if ok else 1
    ok = True

    iso = optimize_pose(ftarm.load_arm("planar_3r_isotropic"), objective="index", effort=0.5)
    eff = float(iso.measures.efficiency)
    print(
        f"1. planar_3r_isotropic, objective index: efficiency {eff:.12f} "
        f"(bar: >= 1 - 1e-6) {'PASS' if eff >= 1 - 1e-6 else 'FAIL'}"
    )
    ok &= eff >= 1 - 1e-6

    held, held_seconds = _cli("panda")
    default, cli_seconds = _cli("panda", "--no-collisions")
    print(
        f"2. ftarm optimize panda (defaults, effort {DEFAULT_EFFORT:g}), end to end:\n"
        f"   constrained (default cell, 10 mm, 5 % margins): worst case {held['value']:.6f} in "
        f"{held_seconds:.2f} s (search {held['seconds']:.2f} s; clearance "
        f"{1e3 * held['min_distance']:.1f} mm, margin {held['limit_margin']:.3f} rad; bar: "
        f"<= 10 s) {'PASS' if held_seconds <= 10 else 'FAIL'}\n"
        f"   --no-collisions: worst case {default['value']:.6f} in {cli_seconds:.2f} s (search "
        f"{default['seconds']:.2f} s; clearance {1e3 * default['min_distance']:.1f} mm, margin "
        f"{default['limit_margin']:.3f} rad)\n"
        f"   the price of the cell: {100 * (1 - held['value'] / default['value']):.2f} % of "
        f"the worst case; time ratio {held_seconds / cli_seconds:.2f}"
    )
    ok &= held_seconds <= 10

    arm = ftarm.load_arm("panda")
    if not args.skip_reference:
        t0 = time.perf_counter()
        ref = optimize_pose(arm, effort=DEFAULT_EFFORT * args.factor, constraints=UNCONSTRAINED)
        ref_seconds = time.perf_counter() - t0
        gap = 1 - default["value"] / ref.value
        print(
            f"3. reference, effort x{args.factor:g}: worst case {ref.value:.6f} in "
            f"{ref_seconds:.1f} s; default is {100 * gap:.3f} % below "
            f"(bar: <= 0.5 %) {'PASS' if gap <= 0.005 else 'FAIL'}"
        )
        ok &= gap <= 0.005

    from scipy.optimize import differential_evolution

    ok &= _done_when(args)

    def worst_case(q: np.ndarray) -> float:
        return -float(ftarm.fault_tolerance(arm.jacobian(q)).worst_case)

    def worst_cases(Q: np.ndarray) -> np.ndarray:
        # scipy passes the population as (n, S) when vectorized=True.
        return -ftarm.fault_tolerance(arm.jacobians(np.atleast_2d(Q.T))).worst_case

    bounds = list(zip(arm.lower, arm.upper, strict=True))
    worst_cases(np.tile(arm.pose("ready")[:, None], (1, 4)))  # load the compiled kernels
    contenders = []
    for label, kwargs in (
        ("scipy differential_evolution, defaults", {"func": worst_case}),
        (
            "the same, vectorised on ftarm's batches",
            {"func": worst_cases, "vectorized": True, "updating": "deferred"},
        ),
    ):
        t0 = time.perf_counter()
        de = differential_evolution(bounds=bounds, seed=0, **kwargs)
        contenders.append((label, -float(de.fun), time.perf_counter() - t0, int(de.nfev)))
    print("4. same objective (worst case) and bounds, one process:")
    print(f"   {'method':<44} {'worst case':>11} {'seconds':>9}")
    for label, value, seconds, _ in contenders:
        print(f"   {label:<44} {value:>11.6f} {seconds:>9.3f}")
    ladder = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 3.0)
    runs = []
    for effort in ladder:
        t0 = time.perf_counter()
        res = optimize_pose(arm, effort=effort, constraints=UNCONSTRAINED)
        runs.append((effort, res.value, time.perf_counter() - t0))
        print(
            f"   {'ftarm optimize_pose, effort ' + format(effort, 'g') + '':<44} "
            f"{res.value:>11.6f} {runs[-1][2]:>9.3f}"
        )
    for label, value, seconds, _ in contenders:
        hit = next((r for r in runs if r[1] >= value - 1e-12), None)
        if hit is None:
            print(f"   vs {label}: no effort reached its value  FAIL")
            if label.endswith("defaults"):
                ok = False
            continue
        ratio = seconds / hit[2]
        verdict = "PASS" if ratio >= 10 else "FAIL"
        bar = (
            " (bar: same or better value in <= 1/10 of the time)"
            if label.endswith("defaults")
            else " (for information)"
        )
        print(
            f"   vs {label}: effort {hit[0]:g} reaches {hit[1]:.6f} >= {value:.6f} "
            f"in {hit[2]:.3f} s, {ratio:.1f}x less time{bar} {verdict}"
        )
        if label.endswith("defaults"):
            ok &= ratio >= 10
    ok &= scaling()
    ok &= structural()
    print("all bars met" if ok else "SOME BARS MISSED")
    return 0 if ok else 1


def _done_when(args: argparse.Namespace) -> bool:
    """Section 5: the constrained searches, timed, verified and referenced."""
    ok = True
    print("5. ftarm optimize panda --clearance 0.02 --limit-margin 0.1 (end to end):")
    options = Constraints(clearance=0.02, limit_margin=0.1)
    for task in ("pose", "position"):
        result, seconds = _cli(
            "panda", "--task", task, "--clearance", "0.02", "--limit-margin", "0.1"
        )
        check = subprocess.run(
            [sys.executable, _VERIFY, "-", "--clearance", "0.02", "--limit-margin", "0.1"],
            input=json.dumps(result),
            capture_output=True,
            text=True,
        )
        report = json.loads(check.stdout)
        verified = check.returncode == 0
        print(
            f"   {task}: worst case {result['value']:.6f} in {seconds:.2f} s (bar: <= 10 s) "
            f"{'PASS' if seconds <= 10 else 'FAIL'}; independent check: "
            f"{1e3 * report['min_distance']:.2f} mm ({' / '.join(report['closest_pair'])}), "
            f"margin {report['limit_margin']:.4f} rad, {report['pairs']} pairs "
            f"{'PASS' if verified else 'FAIL'}"
        )
        ok &= seconds <= 10 and verified
        if args.skip_reference:
            continue
        arm = ftarm.load_arm("panda", task=task)
        refs = [optimize_pose(arm, effort=DEFAULT_EFFORT * args.cell_factor, constraints=options)]
        refs += [optimize_pose(arm, seed=s, constraints=options) for s in (1, 2, 3)]
        best = max(r.value for r in refs)
        gap = 1 - result["value"] / best
        print(
            f"   {task} reference (effort x{args.cell_factor:g} and seeds 1-3): best "
            f"{best:.6f}; the default is {100 * gap:.3f} % below (bar: <= 0.5 %) "
            f"{'PASS' if gap <= 0.005 else 'FAIL'}"
        )
        ok &= gap <= 0.005
    return ok


if __name__ == "__main__":
    sys.exit(main())
