"""An independent, much longer search for the cubes of a map: does the map reach it?

Run: python scripts/verify/verify_map.py MAP.csv [--stride 27] [--effort 3] [--targets 5]

For every ``--stride``-th reachable cube of the CSV (written by ``ftarm map panda --task
position ... --no-collisions --limit-margin 0``, the issue's command), the pose search is run
with the tip held at ``--targets`` points of the cube (its centre, then points 0.35 cell sizes
from it towards alternate corners), each with effort ``--effort`` (``optimize_pose(arm,
target=point)``: inverse-kinematics starts, SLSQP with the tip as an equality constraint; no
sampling binned by cell, no tip box, no neighbours). Every such pose puts the tip inside the
cube, so the best of them is a lower bound of the cube's value; the map's value must reach it
(within 1e-6, relative). It also recomputes the map's value at the map's pose on a fresh
Pinocchio model with one SVD per locked joint.

Prints one line per cube and a summary; exits 1 if a cube falls short.
"""

from __future__ import annotations

import argparse
import csv
import time

import numpy as np
import pinocchio as pin

import ftarm
from ftarm.arm.registry import get_spec
from ftarm.cell.constraints import UNCONSTRAINED
from ftarm.search.optimize import optimize_pose

#: Directions from the centre (alternate corners of the cube).
CORNERS = np.array(
    [[1, 1, 1], [-1, -1, 1], [-1, 1, -1], [1, -1, -1], [-1, -1, -1], [1, 1, -1], [1, -1, 1]]
)


def _fresh_value(q: np.ndarray) -> float:
    """The worst case at ``q`` from a fresh Pinocchio model, one SVD per locked joint."""
    spec = get_spec("panda")
    model = pin.buildModelFromUrdf(str(spec.urdf))
    data = model.createData()
    names = list(spec.joints)
    qp = pin.neutral(model)
    for name, value in zip(names, q, strict=True):
        qp[model.joints[model.getJointId(name)].idx_q] = value
    J = pin.computeFrameJacobian(
        model, data, qp, model.getFrameId(spec.tip), pin.LOCAL_WORLD_ALIGNED
    )
    cols = [model.joints[model.getJointId(name)].idx_v for name in names]
    Jt = J[:3, cols] / spec.length
    return min(np.linalg.svd(np.delete(Jt, f, 1), compute_uv=False)[-1] for f in range(7))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", help="The map's CSV (panda, position task).")
    parser.add_argument("--stride", type=int, default=27, help="Check every N-th reachable cube.")
    parser.add_argument("--effort", type=float, default=3.0, help="Effort of each search.")
    parser.add_argument("--targets", type=int, default=5, help="Points per cube (1 to 8).")
    args = parser.parse_args()
    arm = ftarm.load_arm("panda", task="position")
    with open(args.csv, encoding="utf-8", newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["reachable"] == "1"]
    centres = np.array([[float(r[a]) for a in "xyz"] for r in rows])
    steps = np.concatenate([np.diff(np.unique(centres[:, a])) for a in range(3)])
    size = float(np.min(steps[steps > 1e-9]))
    chosen = rows[:: args.stride]
    short = 0
    gaps = []
    t0 = time.perf_counter()
    for row in chosen:
        centre = np.array([float(row[a]) for a in "xyz"])
        q_map = np.array([float(row[j]) for j in arm.joint_names])
        value = float(row["value"])
        fresh = _fresh_value(q_map)
        points = [centre] + [centre + 0.35 * size * c for c in CORNERS[: args.targets - 1]]
        found = max(
            optimize_pose(arm, target=p, effort=args.effort, constraints=UNCONSTRAINED).value
            for p in points
        )
        gap = (found - value) / max(found, 1e-12)
        gaps.append(gap)
        bad = gap > 1e-6 or abs(fresh - value) > 1e-9
        short += bad
        print(
            f"cube ({centre[0]:.3f}, {centre[1]:.3f}, {centre[2]:.3f}): map {value:.6f} "
            f"(from scratch {fresh:.6f}), longer search {found:.6f} over {len(points)} targets "
            f"{'SHORT' if bad else 'ok'}",
            flush=True,
        )
    print(
        f"{len(chosen)} cubes, {args.targets} targets each at effort {args.effort:g}, "
        f"{time.perf_counter() - t0:.0f} s: the map reaches the longer search in "
        f"{len(chosen) - short}; (longer search - map) / longer search: largest "
        f"{100 * max(gaps):+.4f} %, median {100 * float(np.median(gaps)):+.4f} %"
    )
    return 1 if short else 0


if __name__ == "__main__":
    raise SystemExit(main())
