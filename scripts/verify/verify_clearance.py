"""Check a pose independently: exact collision meshes, the SRDF and the table, joint limits.

Run: python scripts/verify/verify_clearance.py RESULT.json [--clearance 0.02] [--limit-margin 0.1]
     (RESULT.json from ``ftarm optimize ROBOT --json``; ``-`` reads stdin)

This does not use ftarm's collision code. It takes the URDF, SRDF, fixed joints and table
height from the registry entry (robots/ROBOT.toml), builds the *whole* URDF with
Pinocchio (no reduced model), loads the collision meshes as BVH models (no convex hulls), adds
the table as a coal half-space, takes every pair of objects on different joints minus the
SRDF's disabled pairs (``pin.removeCollisionPairs``) and the table against every link that is
not fixed to the base, and computes every pair's exact distance (``pin.computeDistances``) and
mesh collision (``pin.computeCollisions``). It prints one JSON object and exits 1 when the pose
is not clear by the clearance or not inside the limits by the margin.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin


def select_pairs(
    model: pin.Model, geom: pin.GeometryModel, arm_ids: set[int], srdf: str | None
) -> Callable[[int], bool]:
    """Give ``geom`` every pair of its objects an arm joint can move, minus the SRDF's.

    Every pair of objects on different joints (``addAllCollisionPairs``), minus the SRDF's
    disabled pairs, minus the pairs whose relative placement no arm joint changes (no pose can
    fix those). Returns ``moves(joint_id)``: whether an arm joint lies on the joint's chain.
    """

    def moves(jid: int) -> bool:
        while jid > 0:
            if jid in arm_ids:
                return True
            jid = model.parents[jid]
        return False

    geom.addAllCollisionPairs()
    if srdf is not None:
        pin.removeCollisionPairs(model, geom, srdf)
    for pair in list(geom.collisionPairs):
        a, b = geom.geometryObjects[pair.first], geom.geometryObjects[pair.second]
        if not moves(a.parentJoint) and not moves(b.parentJoint):
            geom.removeCollisionPair(pair)
    return moves


def pair_with_moving(
    geom: pin.GeometryModel, index: int, robot_objects: int, moves: Callable[[int], bool]
) -> None:
    """Pair the obstacle ``index`` with every robot object an arm joint moves."""
    for i in range(robot_objects):
        if moves(geom.geometryObjects[i].parentJoint):
            geom.addCollisionPair(pin.CollisionPair(i, index))


def verify(robot: str, joint_names: list[str], q: list[float]) -> dict[str, Any]:
    """Exact distances of the pose ``q`` (arm joints ``joint_names``) of a registry arm."""
    from ftarm.arm.registry import get_spec  # file locations only: no ftarm geometry is used

    spec = get_spec(robot)
    urdf = str(spec.urdf)
    package_dirs = [str(p) for p in spec.package_dirs]
    model = pin.buildModelFromUrdf(urdf)
    geom = pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.COLLISION, package_dirs=package_dirs)
    values = {**spec.fixed, **dict(zip(joint_names, q, strict=True))}
    qf = pin.neutral(model)
    for jid in range(1, model.njoints):
        name = model.names[jid]
        joint = model.joints[jid]
        if name in values and joint.nq == 1:
            qf[joint.idx_q] = values[name]
        elif name in values and joint.nq == 2:
            qf[joint.idx_q : joint.idx_q + 2] = np.cos(values[name]), np.sin(values[name])
    arm_ids = {model.getJointId(n) for n in joint_names}
    robot_objects = len(geom.geometryObjects)
    moves = select_pairs(model, geom, arm_ids, None if spec.srdf is None else str(spec.srdf))
    tables = [o for o in spec.cell.get("obstacle", []) if o["type"] == "plane"]
    for k, plane in enumerate(tables):
        n = np.asarray(plane["normal"], dtype=float)
        n /= np.linalg.norm(n)
        p = np.asarray(plane.get("position", [0, 0, 0]), dtype=float)
        hs = coal.Halfspace(n, float(n @ p))
        index = geom.addGeometryObject(
            pin.GeometryObject(f"plane{k}", 0, 0, pin.SE3.Identity(), hs)
        )
        pair_with_moving(geom, index, robot_objects, moves)
    data = model.createData()
    gdata = pin.GeometryData(geom)
    pin.computeDistances(model, data, geom, gdata, qf)
    pin.computeCollisions(model, data, geom, gdata, qf, False)
    frames = model.frames
    rows = []
    for k, pair in enumerate(geom.collisionPairs):
        d = float(gdata.distanceResults[k].min_distance)
        if gdata.collisionResults[k].isCollision():
            d = min(d, 0.0)
        names = []
        for i in (pair.first, pair.second):
            g = geom.geometryObjects[i]
            names.append(g.name if i >= robot_objects else frames[g.parentFrame].name)
        rows.append((d, names))
    d_min, pair_names = min(rows, key=lambda r: r[0])
    lower = [model.lowerPositionLimit[model.joints[model.getJointId(n)].idx_q] for n in joint_names]
    upper = [model.upperPositionLimit[model.joints[model.getJointId(n)].idx_q] for n in joint_names]
    bounded = [model.joints[model.getJointId(n)].nq == 1 for n in joint_names]
    gaps = [min(v - lo, hi - v) for v, lo, hi, b in zip(q, lower, upper, bounded, strict=True) if b]
    return {
        "robot": robot,
        "pairs": len(rows),
        "min_distance": d_min,
        "closest_pair": pair_names,
        "limit_margin": float(min(gaps)) if gaps else None,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("result", help="JSON of 'ftarm optimize ... --json' ('-': stdin)")
    parser.add_argument("--clearance", type=float, default=0.0, help="Required distance [m].")
    parser.add_argument("--limit-margin", type=float, default=0.0, help="Required margin [rad].")
    args = parser.parse_args()
    text = sys.stdin.read() if args.result == "-" else Path(args.result).read_text()
    result = json.loads(text)
    report = verify(result["robot"], result["joint_names"], result["q"])
    report["clear"] = report["min_distance"] >= args.clearance
    report["inside_limits"] = report["limit_margin"] is None or (
        report["limit_margin"] >= args.limit_margin
    )
    print(json.dumps(report))
    return 0 if report["clear"] and report["inside_limits"] else 1


if __name__ == "__main__":
    sys.exit(main())
