"""Measure and choose the search of ``ftarm limits``: four searches side by side in one run.

Run: python scripts/bench/bench_limits.py [--seeds 3] [--cube-size 0.01]
     python scripts/bench/bench_limits.py --panda [--out DIR]
     python scripts/bench/bench_limits.py --panda-probability [--panda-region R]
         [--panda-cube-size 0.05]

``--panda``: the Panda in its default cell over 0.3:0.6,-0.15:0.15,0.2:0.5 at 5 cm (216
cubes), through the command line as a user runs it: ``ftarm limits`` (seeded with the
narrowed elbow), then ``ftarm reach`` with the elbow alone narrowed to -2.5:-1.5 (the healthy
arm free, as the README's reach section, and inside the box), the command the limits output
gives to repeat its verdict (the tolerant cubes must be the same), and plain ``reach`` with
the designed lock ranges (the healthy arm free: every designed tolerant cube must be tolerant
there too). Prints the counts and the designed ranges; ``--out`` keeps the limits outputs
(for ``ftarm show panda --limits DIR/panda_limits.json``).

``--panda-probability``: the same region (or ``--panda-region``; cubes of ``--panda-cube-size``),
``panda_joint4`` failing with probability 0.5 and every other joint 0.001: ``ftarm limits`` with
``--objective area`` and with ``--objective probability`` (both reporting the mean P(complete)
of their verdict at the same effort), then ``ftarm reach`` with the probability design's
``reach_command`` and the same probabilities (its mean must be the design's). Prints each box,
its tolerant cubes, its mean P and the seconds.

On ``planar_3r`` (links 1/3 m, limits ±π) over -1:1,-1:1 at ``--cube-size``, the objective
``area``, for each seed: ``design_limits`` with method ``hybrid`` (the default: Nelder-Mead
from the best 6 of 400 random boxes, then a coordinate search), ``nelder-mead`` (no finish),
``coordinate`` (a coordinate search from each of the 6 instead) and ``random`` (the best of as
many random boxes as the hybrid scored: the same budget). Prints the FTW area each finds (scored
on every target), the boxes scored and the seconds, then the mean of each method. Times are of
a shared machine: compare them with each other, not with another run.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import shlex
import subprocess
import sys
import tempfile
import time

import numpy as np

from ftarm.failure.limits import design_limits
from ftarm.failure.tolerant_workspace import PlanarChain

PANDA_REGION = ("--region", "0.3:0.6,-0.15:0.15,0.2:0.5", "--cube-size", "0.05")
ELBOW = ("--lock-range", "panda_joint4=-2.5:-1.5")


def _ftarm(*argv: str) -> dict:
    """Run ``ftarm ARGV --json`` as a user does; its JSON and the seconds it took."""
    start = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "ftarm", *argv, "--json"], check=True, capture_output=True, text=True
    )
    payload = json.loads(out.stdout)
    payload["_seconds"] = time.perf_counter() - start
    return payload


def _tolerant(reach: dict) -> set[tuple[str, ...]]:
    return {tuple(f"{v:.9g}" for v in t["target"]) for t in reach["targets"] if t["tolerant"]}


def panda(out: str | None) -> None:
    """The Panda's designed limits against the elbow alone, each confirmed by reach."""
    folder = out or tempfile.mkdtemp(prefix="ftarm-limits-")
    d = _ftarm("limits", "panda", *PANDA_REGION, "--start", ELBOW[1], "--out", folder, "--force")
    with open(d["csv"], newline="") as f:
        mine = {(r["x"], r["y"], r["z"]) for r in csv.DictReader(f) if r["tolerant"] == "1"}
    elbow = _ftarm("reach", "panda", *PANDA_REGION, *ELBOW)
    strict = _ftarm("reach", "panda", *PANDA_REGION, *ELBOW, "--healthy-in-lock-ranges")
    argv = shlex.split(d["reach_command"])[1:]
    again = _ftarm(*argv)
    plain = _ftarm(*[a for a in argv if a != "--healthy-in-lock-ranges"])
    print(f"designed limits (ftarm limits, {d['_seconds']:.0f} s wall):")
    for j, (lo, hi) in d["limits"].items():
        print(f"  {j}: {lo:.3f}:{hi:.3f} rad")
    h = d["healthy"]["cubes"]
    print(f"  failure tolerant: {d['cubes']} of 216 cubes ({h} reachable inside the box); "
          f"search: {d['search']['effort']}, confirmed {d['search']['confirmed']}; verdict "
          f"effort {d['verdict']['effort']}")  # fmt: skip
    print(f"elbow alone (-2.5:-1.5), healthy arm free: {elbow['tolerant_count']} of 216 "
          f"tolerant; healthy arm inside the box: {strict['tolerant_count']} "
          f"({strict['reachable_count']} reachable)")  # fmt: skip
    same = _tolerant(again) == mine
    print(f"reach_command repeated: {again['tolerant_count']} tolerant, the same cubes: {same}")
    covered = mine <= _tolerant(plain)
    print(f"plain reach with the designed lock ranges: {plain['tolerant_count']} tolerant; "
          f"every designed tolerant cube among them: {covered}")  # fmt: skip
    print(f"outputs in {folder}")


#: panda_joint4 far likelier to fail than the other joints.
LIKELY = tuple(
    a
    for j in range(1, 8)
    for a in ("--failure-probability", f"panda_joint{j}={0.5 if j == 4 else 0.001}")
)


def panda_probability(where: str, size: float) -> None:
    """The Panda's limits designed for area and for probability, the elbow likeliest to fail."""
    region = ("--region", where, "--cube-size", repr(size))
    runs = {o: _ftarm("limits", "panda", *region, *LIKELY, "--objective", o) for o in
            ("area", "probability")}  # fmt: skip
    for objective, d in runs.items():
        print(f"--objective {objective} ({d['_seconds']:.0f} s wall, {d['targets']} cubes):")
        for j, (lo, hi) in d["limits"].items():
            print(f"  {j}: {lo:.3f}:{hi:.3f} rad ({hi - lo:.3f} wide)")
        search = d["probability_search_targets"]
        print(
            f"  failure tolerant {d['cubes']} ({d['healthy']['cubes']} reachable inside the box);"
            f" mean P(complete) {d['probability']:.6f} (search verdicts in {search} cubes);"
            f" confirmed {d['search']['confirmed']}"
        )
    again = _ftarm(*shlex.split(runs["probability"]["reach_command"])[1:])  # with LIKELY
    mine = runs["probability"]["probability"]
    print(
        "reach_command of the probability design with the same probabilities: mean "
        f"{again['probability']:.6f} (the design's: {mine:.6f})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--cube-size", type=float, default=0.01)
    parser.add_argument("--panda", action="store_true", help="the Panda's design (see above)")
    parser.add_argument("--out", help="with --panda: keep the limits outputs in this folder")
    parser.add_argument(
        "--panda-probability", action="store_true", help="area against probability (see above)"
    )
    parser.add_argument("--panda-region", default=PANDA_REGION[1])
    parser.add_argument("--panda-cube-size", type=float, default=0.05)
    args = parser.parse_args()
    if args.panda_probability:
        panda_probability(args.panda_region, args.panda_cube_size)
        return
    if args.panda:
        panda(args.out)
        return
    chain = PlanarChain((1 / 3,) * 3, (-math.pi,) * 3, (math.pi,) * 3)
    s = args.cube_size
    xs = np.arange(-1 + s / 2, 1, s)
    X, Y = np.meshgrid(xs, xs)
    targets = np.stack([X.ravel(), Y.ravel()], axis=1)
    rows: dict[str, list[tuple[float, int, float]]] = {}
    for seed in range(args.seeds):
        budget = 0
        for method in ("hybrid", "nelder-mead", "coordinate", "random"):
            samples = budget if method == "random" else 400
            start = time.perf_counter()
            d = design_limits(
                chain,
                targets,
                cell=s * s,
                seed=seed,
                method=method,
                samples=samples,  # type: ignore[arg-type]
            )
            seconds = time.perf_counter() - start
            budget = budget or d.evaluations
            rows.setdefault(method, []).append((d.area, d.evaluations, seconds))
            print(f"seed {seed} {method:12s} area {d.area:.4f} m^2  {d.evaluations:5d} boxes  "
                  f"{seconds:6.1f} s", flush=True)  # fmt: skip
    print("\nmean over seeds:")
    for method, values in rows.items():
        a, n, t = (float(np.mean([v[i] for v in values])) for i in range(3))
        print(f"{method:12s} area {a:.4f} m^2 (worst {min(v[0] for v in values):.4f})  "
              f"{n:6.0f} boxes  {t:6.1f} s")  # fmt: skip


if __name__ == "__main__":
    main()
