"""What a collision check costs per pose, and how conservative the convex hulls are.

Run: python scripts/bench/bench_collision.py [--robot panda] [--poses 300]

Side by side in one run, on the same Sobol poses of the arm with its SRDF and default cell:
1. exact distances of every pair on the BVH meshes (``pin.computeDistances``);
2. the same on the convex hulls;
3. the search's constraint: bounding spheres, then hull distances and gradients of the pairs
   within clearance + 2 x band (:meth:`ftarm.cell.collision.CollisionModel.distances`);
4. the global stage's clearance test (:meth:`~ftarm.cell.collision.CollisionModel.is_clear`);
5. the report on exact meshes, bounded by the hulls
(:meth:`~ftarm.cell.collision.CollisionModel.check`).
Then the hull's conservativeness: mesh minus hull distance of every pair at clear poses.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

import ftarm
from ftarm.cell.collision import arm_collision_model
from ftarm.cell.constraints import BAND, DEFAULT_CLEARANCE


def _per_pose(fn, Q) -> float:  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    for q in Q:
        fn(q)
    return (time.perf_counter() - t0) / len(Q) * 1e3


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--poses", type=int, default=300)
    args = parser.parse_args()
    arm = ftarm.load_arm(args.robot)
    cm = arm_collision_model(arm)
    Q = arm.sample(args.poses, seed=7)
    info = cm.describe()
    print(
        f"{args.robot}: {info['self_pairs']} self pairs ({info['pair_source']}), "
        f"{info['cell_pairs']} with the cell; {args.poses} poses; ms per pose:"
    )

    def bvh(q):  # type: ignore[no-untyped-def]
        pin.computeDistances(cm.model, cm.data, cm.mesh, cm.mesh_data, cm.to_pin(q))

    def hull(q):  # type: ignore[no-untyped-def]
        pin.computeDistances(cm.model, cm.data, cm.hull, cm.hull_data, cm.to_pin(q))

    within = DEFAULT_CLEARANCE + 2 * BAND
    rows = [
        ("exact BVH meshes, every pair", _per_pose(bvh, Q)),
        ("convex hulls, every pair", _per_pose(hull, Q)),
        (
            f"hulls + gradients, pairs within {within * 1e3:g} mm",
            _per_pose(lambda q: cm.distances(q, within=within, gradients=True), Q),
        ),
        ("clearance test (global stage)", _per_pose(lambda q: cm.is_clear(q, 0.01), Q)),
        ("exact report, bounded by the hulls", _per_pose(cm.check, Q)),
    ]
    base = rows[0][1]
    for label, ms in rows:
        print(f"   {label:<46} {ms:8.3f} ms  ({base / ms:5.1f}x faster than exact)")
    gaps = []
    for q in Q:
        qp = cm.to_pin(q)
        pin.computeDistances(cm.model, cm.data, cm.mesh, cm.mesh_data, qp)
        pin.computeDistances(cm.model, cm.data, cm.hull, cm.hull_data, qp)
        mesh = np.array([r.min_distance for r in cm.mesh_data.distanceResults])
        hulls = np.array([r.min_distance for r in cm.hull_data.distanceResults])
        clear = (hulls > 0) & (mesh > 0)
        gaps.extend((mesh - hulls)[clear])
    gap = np.array(gaps) * 1e3
    print(
        "hull conservativeness, mesh - hull distance over clear pairs [mm]: "
        + ", ".join(
            f"p{p} {v:.3f}"
            for p, v in zip((50, 95, 99, 100), np.percentile(gap, (50, 95, 99, 100)), strict=True)
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
