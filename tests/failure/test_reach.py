r"""Tests of ftarm.failure.reach against the closed form of the planar 3R arms, witnesses by forward
kinematics, lock ranges, and the sweep on a local two-worker cluster against the embedded one.

The closed form. Links l1, l2, l3, joints about z with limits [-pi, pi] (every angle), a target
at distance r and bearing phi from the base. A planar 2R with links a, b and free joints
reaches the annulus |a - b| <= rho <= a + b. Locking one joint leaves such a 2R:

- joint 1 at alpha: joint 2 sits at l1 (cos alpha, sin alpha), and the target is reachable
  iff |l2 - l3| <= rho <= l2 + l3 with rho^2 = r^2 + l1^2 - 2 r l1 cos(alpha - phi);
- joint 2 at beta: joints 1 and 3 are d apart, d^2 = l1^2 + l2^2 + 2 l1 l2 cos(beta), and the
  target is reachable iff |r - l3| <= d <= r + l3;
- joint 3 at gamma: joint 2 and the tip are e apart, e^2 = l2^2 + l3^2 + 2 l2 l3 cos(gamma), and
  the target is reachable iff |r - l1| <= e <= r + l1.

Each condition reads ``c1 <= cos(theta - s) <= c2``, so the stranding angles are the arcs
where the cosine leaves [c1, c2], bounded by ``s +- arccos(c)``. A target is failure tolerant
for lock ranges [lo_f, hi_f] iff every condition holds over the whole range, i.e. at the
extremes of the cosine over the range (its ends, and 0 or pi when the range contains them).
For the equal-link planar_3r (l = 1/3) and full ranges this leaves only the circle r = 1/3:
locking joint 2 or 3 at pi folds two links onto each other and needs r = l exactly, and
locking joint 1 needs r + l <= 2 l. So away from that circle no target is tolerant with full
ranges, and narrowed ranges make a region of tolerant targets.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator

import numpy as np
import pytest

from ftarm.arm.arm import load_arm
from ftarm.arm.ik import IKSettings
from ftarm.cell.constraints import UNCONSTRAINED
from ftarm.exceptions import InvalidInputError, JointNotFoundError, LockRangeError
from ftarm.failure.reach import (
    CHUNK_TARGETS,
    LockRange,
    ReachSettings,
    lock_ranges,
    reach_targets,
    start_groups,
    stranded_intervals,
)
from ftarm.workmap.grid import Grid

# --------------------------------------------------------------------------------------------
# The closed form
# --------------------------------------------------------------------------------------------


def links(name: str) -> tuple[float, float, float]:
    """Link lengths [m] of a planar 3R arm, read from its model (joint origins and tip)."""
    arm = load_arm(name)
    pts = [np.array(arm.kin.model.jointPlacements[i].translation) for i in range(2, 4)]
    tip = np.array(arm.kin.model.frames[arm._tip_id].placement.translation)
    return float(np.linalg.norm(pts[0])), float(np.linalg.norm(pts[1])), float(np.linalg.norm(tip))


def cosine_bounds(lengths: tuple[float, float, float], x: np.ndarray, joint: int):
    """(s, c1, c2): ``joint`` locked at theta reaches x iff c1 <= cos(theta - s) <= c2."""
    l1, l2, l3 = lengths
    r, phi = float(np.hypot(*x)), float(math.atan2(x[1], x[0]))
    if joint == 0:
        base = r * r + l1 * l1
        return phi, (base - (l2 + l3) ** 2) / (2 * r * l1), (base - (l2 - l3) ** 2) / (2 * r * l1)
    a, b, c = (l1, l2, l3) if joint == 1 else (l2, l3, l1)
    return (
        0.0,
        ((r - c) ** 2 - a * a - b * b) / (2 * a * b),
        ((r + c) ** 2 - a * a - b * b) / (2 * a * b),
    )


def reachable_closed(lengths, x, joint: int, theta: np.ndarray) -> np.ndarray:
    s, c1, c2 = cosine_bounds(lengths, x, joint)
    cos = np.cos(theta - s)
    return (cos >= c1) & (cos <= c2)


def intervals_closed(lengths, x, joint: int, lo: float, hi: float) -> list[tuple[float, float]]:
    """The stranding intervals in [lo, hi], from the critical angles s +- arccos(c)."""
    s, c1, c2 = cosine_bounds(lengths, x, joint)
    cuts = [lo, hi]
    for c in (c1, c2):
        if -1 < c < 1:
            for root in (s + math.acos(c), s - math.acos(c)):
                for k in range(-2, 3):
                    a = root + 2 * math.pi * k
                    if lo < a < hi:
                        cuts.append(a)
    cuts.sort()
    out: list[tuple[float, float]] = []
    for a, b in itertools.pairwise(cuts):
        if b - a < 1e-12 or reachable_closed(lengths, x, joint, np.array([0.5 * (a + b)]))[0]:
            continue
        if out and abs(out[-1][1] - a) < 1e-12:
            out[-1] = (out[-1][0], b)
        else:
            out.append((a, b))
    return out


def cos_range(lo: float, hi: float, shift: float) -> tuple[float, float]:
    """Smallest and largest cos(theta - shift) over theta in [lo, hi]."""
    a, b = lo - shift, hi - shift
    values = [math.cos(a), math.cos(b)]
    for k in range(-3, 4):
        if a <= 2 * math.pi * k <= b:
            values.append(1.0)
        if a <= math.pi + 2 * math.pi * k <= b:
            values.append(-1.0)
    return min(values), max(values)


def tolerant_closed(lengths, x, ranges: list[tuple[float, float]]) -> bool:
    """The derived failure-tolerant set: every condition at the cosine's extremes."""
    for joint, (lo, hi) in enumerate(ranges):
        s, c1, c2 = cosine_bounds(lengths, x, joint)
        cmin, cmax = cos_range(lo, hi, s)
        if cmin < c1 or cmax > c2:
            return False
    return True


def angle_slack(lengths, x, joint: int, th: np.ndarray) -> np.ndarray:
    """How far [m] the target is inside (positive) or outside (negative) the annulus of the
    2R left with ``joint`` locked at each angle ``th``."""
    l1, l2, l3 = lengths
    r = float(np.hypot(*x))
    if joint == 0:
        rho = np.hypot(x[0] - l1 * np.cos(th), x[1] - l1 * np.sin(th))
        return np.minimum(l2 + l3 - rho, rho - abs(l2 - l3))
    a, b, c = (l1, l2, l3) if joint == 1 else (l2, l3, l1)
    d = np.sqrt(np.maximum(a * a + b * b + 2 * a * b * np.cos(th), 0.0))
    return np.minimum(d - abs(r - c), r + c - d)


def slack(lengths, x, ranges) -> float:
    """Smallest distance [m] of the reachability conditions from failing, over dense angles:
    positive inside the tolerant set, negative outside."""
    return min(
        float(angle_slack(lengths, x, joint, np.linspace(lo, hi, 4001)).min())
        for joint, (lo, hi) in enumerate(ranges)
    )


def test_the_closed_form_against_dense_sampling() -> None:
    """The derived tolerant set is the dense-sampled one, and the stranded intervals are
    where the per-angle condition fails (a check of the derivation itself)."""
    lengths = links("planar_3r")
    rng = np.random.default_rng(4)
    full = [(-math.pi, math.pi)] * 3
    narrow = [(-0.4, 0.4), (0.8, 1.6), (0.8, 1.6)]
    for x in rng.uniform(-1, 1, (200, 2)):
        for ranges in (full, narrow):
            s = slack(lengths, x, ranges)
            if abs(s) > 1e-3:
                assert tolerant_closed(lengths, x, ranges) == (s > 0)
        for joint in range(3):
            th = np.linspace(-math.pi, math.pi, 2001)
            inside = np.zeros_like(th, dtype=bool)
            for a, b in intervals_closed(lengths, x, joint, -math.pi, math.pi):
                inside |= (th >= a) & (th <= b)
            ok = reachable_closed(lengths, x, joint, th)
            np.testing.assert_array_equal(inside, ~ok)
    assert np.isclose(links("planar_3r"), 1 / 3).all()


# --------------------------------------------------------------------------------------------
# ftarm against it
# --------------------------------------------------------------------------------------------

SETTINGS = ReachSettings(angles=24, bisections=7)


def disc_targets(count: int, seed: int, reach: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = reach * np.sqrt(rng.uniform(0.0025, 0.95, count))  # not within 2.5 % of the rims
    a = rng.uniform(-math.pi, math.pi, count)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def well_separated(lengths, x, joint: int, lo: float, hi: float, step: float) -> bool:
    """Every closed-form stranding interval of ``joint`` and every gap between them spans at
    least three grid steps, so a grid of that step sees each of them (away from the
    boundary)."""
    cuts = [lo, hi]
    for a, b in intervals_closed(lengths, x, joint, lo, hi):
        cuts += [a, b]
    cuts = sorted(set(cuts))
    return all(b - a >= 3 * step for a, b in itertools.pairwise(cuts))


@pytest.mark.parametrize("name", ["planar_3r", "planar_3r_isotropic"])
@pytest.mark.parametrize("narrowed", [False, True])
def test_verdicts_agree_with_the_closed_form(name: str, narrowed: bool) -> None:
    arm = load_arm(name)
    lengths = links(name)
    ranges = [(-0.4, 0.4), (0.8, 1.6), (0.8, 1.6)] if narrowed else [(-math.pi, math.pi)] * 3
    lock = {j: r for j, r in zip(arm.joint_names, ranges, strict=True)} if narrowed else None
    targets = disc_targets(40, seed=11, reach=sum(lengths))
    result = reach_targets(arm, targets, lock=lock, settings=SETTINGS, constraints=UNCONSTRAINED)
    assert [t.target for t in result.targets] == [tuple(x) for x in targets]  # file order
    res = result.angle_resolution()
    compared = tolerant_seen = 0
    for x, t in zip(targets, result.targets, strict=True):
        assert t.reachable  # every target lies inside the disc of radius l1 + l2 + l3
        s = slack(lengths, x, ranges)
        if abs(s) > 0.01:  # away from the boundary of the tolerant set
            assert t.tolerant == tolerant_closed(lengths, x, ranges) == (s > 0)
            tolerant_seen += t.tolerant
        for f, (lo, hi) in enumerate(ranges):
            jr = t.joints[f]
            # Every verdict at an angle where the target is more than 1 mm inside or outside
            # the locked arm's annulus is the closed form's (the IK tolerance is 0.1 mm).
            truth = reachable_closed(lengths, x, f, jr.angles)
            far = np.abs(angle_slack(lengths, x, f, jr.angles)) > 1e-3
            np.testing.assert_array_equal(jr.reachable[far], truth[far])
            step = (hi - lo) / (SETTINGS.angles - 1)
            if well_separated(lengths, x, f, lo, hi, step):
                closed = intervals_closed(lengths, x, f, lo, hi)
                assert len(jr.intervals) == len(closed), (x, f, jr.intervals, closed)
                tol = res[arm.joint_names[f]] + 5e-3
                for (a, b), (ca, cb) in zip(jr.intervals, closed, strict=True):
                    assert abs(a - ca) <= tol and abs(b - cb) <= tol
                compared += 1
    assert compared > 40  # most (target, joint) pairs were compared
    if narrowed:
        assert 0 < tolerant_seen < len(targets)  # the narrowed ranges leave a tolerant region
    else:
        assert result.tolerant_count == 0  # only the circle r = l1 would be


def test_every_witness_checks_out_by_forward_kinematics() -> None:
    arm = load_arm("planar_3r")
    result = reach_targets(
        arm, disc_targets(10, seed=3, reach=1.0), settings=SETTINGS, constraints=UNCONSTRAINED
    )
    assert result.check.ok and result.check.witnesses > 100
    for t in result.targets:
        for jr in t.joints:
            for angle, ok, q in zip(jr.angles, jr.reachable, jr.witnesses, strict=True):
                if not ok:
                    assert np.all(np.isnan(q))
                    continue
                assert q[jr.joint] == angle  # exactly the lock angle
                _, p = arm.tip_pose(q)
                assert np.linalg.norm(p[:2] - np.array(t.target)) <= 1e-4
                assert np.all(q >= arm.kin.lower) and np.all(q <= arm.kin.upper)


def test_unreachable_is_a_verdict_with_its_effort() -> None:
    arm = load_arm("planar_3r")
    result = reach_targets(
        arm,
        [[1.2, 0.0], [0.5, 0.0]],
        settings=ReachSettings(angles=4, starts=8),
        constraints=UNCONSTRAINED,
    )
    far, near = result.targets
    assert not far.reachable and not far.tolerant and far.witness is None and not far.joints
    assert far.runs == 0 and far.verdict == "certified"  # beyond l1 + l2 + l3: no search
    assert near.reachable and near.verdict is None
    d = result.to_dict()
    assert d["search"]["starts"] == 8 and d["search"]["iterations"] == 100
    assert d["reachable_count"] == 1 and d["count"] == 2
    assert d["targets"][0] == {
        "target": [1.2, 0.0],
        "reachable": False,
        "tolerant": False,
        "verdict": {"verdict": "certified", "by": "distance bound"},
        "stranded_by": [],
        "witness": None,
    }
    # Locking the elbow at pi folds the arm: 0.5 m is out of reach there, and no bound says so
    # (joint 2 is not the base): a search verdict with its effort.
    elbow = near.joints[1]
    assert elbow.intervals and set(elbow.verdicts) == {"search"}
    row = d["targets"][1]["stranded_by"]
    listed = {s["joint"]: s for s in row}
    assert listed["joint2"]["verdicts"][0] == {
        "verdict": "search",
        "starts": 8,
        "bisection_starts": 8,
        "angles": 4,
        "bisections": 5,
        "iterations": 100,
    }


def test_a_locked_base_is_certified_by_the_distance_bound() -> None:
    """Joint 1 of the planar 3R locked opposite a target at 0.5 m leaves joint 2 at 5/6 m
    from it, beyond the 2/3 m the last two links reach: certified, with the closed form's
    ends."""
    arm = load_arm("planar_3r")
    result = reach_targets(
        arm, [[0.5, 0.0]], settings=ReachSettings(angles=6), constraints=UNCONSTRAINED
    )
    base = result.targets[0].joints[0]
    assert base.verdicts == ("certified", "certified")  # around pi, split at the range's ends
    (a0, b0), (a1, b1) = base.intervals
    edge = math.acos(-0.25)  # rho^2 = 1/4 + 1/9 - cos(a) / 3 > 4/9
    res = result.angle_resolution()["joint1"]
    assert (a0, b1) == (result.ranges[0].lower, result.ranges[0].upper)
    assert abs(b0 + edge) <= res and abs(a1 - edge) <= res
    counts = result.to_dict()["search"]["verdicts"]
    assert counts["certified"] >= 1


def test_a_region_reports_volumes_and_the_pose_task_works() -> None:
    arm = load_arm("planar_3r")
    grid = Grid.over([(0.2, 0.6), (-0.1, 0.1)], 0.1)
    result = reach_targets(
        arm,
        grid.centres(),
        grid=grid,
        source="region",
        lock={"joint1": (-0.3, 0.3)},
        settings=ReachSettings(angles=6, bisections=3),
        constraints=UNCONSTRAINED,
    )
    d = result.to_dict()
    assert d["region"]["shape"] == [4, 2] and d["count"] == 8
    assert d["reachable_volume"] == pytest.approx(8 * 0.01)
    assert d["tolerant_volume"] == pytest.approx(d["tolerant_count"] * 0.01)
    assert d["lock_ranges"][0] == {"joint": "joint1", "lower": -0.3, "upper": 0.3, "narrowed": True}
    assert d["tolerance"]["orientation"] is None
    pose = load_arm("panda", task="pose")
    R, p = pose.tip_pose(pose.pose("ready"))
    import pinocchio as pin

    target = np.concatenate([p, pin.rpy.matrixToRpy(R)])
    small = reach_targets(pose, [target], settings=ReachSettings(angles=3, bisections=1, starts=4))
    t = small.targets[0]
    assert t.reachable and small.check.ok
    assert small.to_dict()["tolerance"]["orientation"] == 1e-3


def test_witnesses_are_clear_of_the_cell_and_the_table_is_not_reachable() -> None:
    """With the default cell (the table at z = 0) and clearance, every witness is clear on the
    exact meshes, and a target under the table top is reachable only without the cell."""
    arm = load_arm("panda", task="position")
    targets = [[0.5, 0.0, 0.3], [0.5, 0.0, -0.05]]
    cfg = ReachSettings(angles=3, bisections=1, starts=8)
    cell = reach_targets(arm, targets, settings=cfg)
    bare = reach_targets(arm, targets, settings=cfg, constraints=UNCONSTRAINED)
    assert [t.reachable for t in cell.targets] == [True, False]
    assert [t.reachable for t in bare.targets] == [True, True]
    assert cell.targets[1].verdict == "search"  # within the reach: only the search says no
    assert cell.to_dict()["targets"][1]["verdict"] == {
        "verdict": "search",
        "starts": 8,
        "bisection_starts": 8,
        "angles": 3,
        "bisections": 1,
        "iterations": 100,
    }
    assert cell.constraints["collisions"] and cell.constraints["clearance"] == 0.01
    assert bare.constraints["collisions"] is False
    from ftarm.cell.collision import arm_collision_model

    model = arm_collision_model(arm)
    t = cell.targets[0]
    poses = [t.witness] + [
        w for j in t.joints for w, ok in zip(j.witnesses, j.reachable, strict=True) if ok
    ]
    margins = np.array(cell.constraints["limit_margins"])
    for q in poses[:: max(1, len(poses) // 12)]:
        assert model.check(q).min_distance >= 0.01  # exact meshes
    for j in t.joints:
        free = np.delete(j.witnesses[j.reachable], j.joint, axis=1)
        lo = np.delete(arm.kin.lower + margins, j.joint)
        hi = np.delete(arm.kin.upper - margins, j.joint)
        assert np.all(free >= lo) and np.all(free <= hi)  # the free joints keep the margins


def test_stranded_intervals_end_halfway_or_at_the_range() -> None:
    lock = LockRange(0, "j", -1.0, 1.0, False)
    angles = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
    ok = np.array([False, True, False, False, True])
    assert stranded_intervals(angles, ok, lock) == ((-1.0, -0.75), (-0.25, 0.75))
    assert stranded_intervals(angles, np.zeros(5, bool), lock) == ((-1.0, 1.0),)
    assert stranded_intervals(angles, np.ones(5, bool), lock) == ()
    assert start_groups(16) == [(0, 1), (1, 4), (4, 16)]
    assert start_groups(5) == [(0, 1), (1, 4), (4, 5)]
    assert LockRange(0, "j", 0.5, 0.5, True).grid(7).tolist() == [0.5]


def test_bad_lock_ranges_carry_their_data() -> None:
    arm = load_arm("panda")
    with pytest.raises(JointNotFoundError, match="did you mean 'panda_joint4'"):
        lock_ranges(arm, {"panda_joint44": (0.0, 1.0)})
    with pytest.raises(LockRangeError, match="lowest above its highest") as err:
        lock_ranges(arm, {"panda_joint4": (-1.0, -2.0)})
    assert err.value.joint == "panda_joint4" and err.value.limits[0] == arm.kin.lower[3]
    with pytest.raises(LockRangeError, match="leaves the joint's limits") as err:
        lock_ranges(arm, {"panda_joint4": (-1.0, 0.5)})
    assert "degrees" not in str(err.value)  # 0.5 rad is plausibly meant
    with pytest.raises(LockRangeError, match=r"limits.*is it in degrees\? ftarm takes radians"):
        lock_ranges(arm, {"panda_joint4": (-90.0, -10.0)})
    with pytest.raises(LockRangeError, match="finite"):
        lock_ranges(arm, {"panda_joint4": (math.nan, 0.5)})
    assert "--" not in str(err.value)  # a library message names no command-line flag
    with pytest.raises(InvalidInputError, match="at least 1"):
        ReachSettings(angles=0)
    with pytest.raises(InvalidInputError, match="2 values"):
        reach_targets(load_arm("planar_3r"), [[0.1, 0.2, 0.3]])


# --------------------------------------------------------------------------------------------
# On a local cluster
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster() -> Iterator:
    from ftarm.executor import DaskExecutor

    with DaskExecutor.local(2) as ex:
        ex.warm_up()
        yield ex


@pytest.mark.cluster
@pytest.mark.slow
def test_the_sweep_on_a_two_worker_cluster_is_the_embedded_one(cluster) -> None:
    arm = load_arm("panda", task="position")
    grid = Grid.over([(0.3, 0.6), (-0.15, 0.15), (0.3, 0.5)], 0.075)
    assert len(grid.centres()) > CHUNK_TARGETS  # more than one chunk
    cfg = ReachSettings(angles=4, bisections=2, starts=4, ik=IKSettings(iterations=60))
    lock = {"panda_joint4": (-2.5, -1.0)}
    done: list[int] = []
    remote = reach_targets(
        arm, grid.centres(), lock=lock, settings=cfg, executor=cluster, progress=done.append
    )  # with the default cell: the workers build the collision model from the URDF text
    embedded = reach_targets(arm, grid.centres(), lock=lock, settings=cfg)
    assert remote.to_dict() == embedded.to_dict()  # every float, exactly
    for a, b in zip(remote.targets, embedded.targets, strict=True):
        for ja, jb in zip(a.joints, b.joints, strict=True):
            np.testing.assert_array_equal(ja.witnesses, jb.witnesses)
    assert sum(done) == len(grid.centres())
    assert cluster.last_run is not None
    assert set(cluster.last_run.by_worker) <= set(cluster.worker_addresses())


# --------------------------------------------------------------------------------------------
# Narrow windows: near the boundary, and a non-redundant arm
# --------------------------------------------------------------------------------------------


def rim_targets(count: int, seed: int, radii: tuple[float, float]) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = rng.uniform(*radii, count)
    a = rng.uniform(-math.pi, math.pi, count)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def assert_windows_agree(lengths, x, jr, lo: float, hi: float, res: float, tol: float) -> int:
    """Dense angles farther than ``res`` from every reported end agree with the closed form
    up to the IK tolerance ``tol`` [m], both ways; returns how many angles were compared."""
    th = np.linspace(lo, hi, 4001)
    stranded = np.zeros_like(th, dtype=bool)
    ends = [lo, hi]
    for a, b in jr.intervals:
        stranded |= (th >= a) & (th <= b)
        ends += [a, b]
    inner = [e for e in ends if lo < e < hi]
    far = np.ones_like(th, dtype=bool)
    for e in inner:
        far &= np.abs(th - e) > res * (1 + 1e-6)
    s = angle_slack(lengths, x, jr.joint, th)
    false_reachable = far & ~stranded & (s < -tol)
    false_stranded = far & stranded & (s > tol)
    assert not false_reachable.any(), (x, jr.joint, jr.intervals, th[false_reachable][:3])
    assert not false_stranded.any(), (x, jr.joint, jr.intervals, th[false_stranded][:3])
    return int(far.sum())


@pytest.mark.parametrize(
    ("name", "radii"),
    [
        ("planar_3r", (1.0 - 1e-3, 1.0 - 1e-5)),  # 1 mm inside the outer rim
        ("planar_3r_isotropic", (0.8928 - 1e-3, 0.8928 - 1e-5)),
        ("planar_3r", (1 / 3 + 1e-5, 1 / 3 + 1e-3)),  # joint 1's stranding window is narrow
    ],
)
def test_narrow_windows_near_a_rim_agree_with_the_closed_form(name, radii) -> None:
    """Targets within 1 mm of a rim, where the reachable lock angles are windows narrower
    than the grid step: no false reachable and no false stranded angle, beyond the stated
    resolution and the IK tolerance."""
    arm = load_arm(name)
    lengths = links(name)
    if name == "planar_3r_isotropic":
        radii = (sum(lengths) - 1e-3, sum(lengths) - 1e-5)
    targets = rim_targets(12, seed=5, radii=radii)
    cfg = ReachSettings(angles=12, bisections=6)
    result = reach_targets(arm, targets, settings=cfg, constraints=UNCONSTRAINED)
    res = result.angle_resolution()
    tol = cfg.ik.position_tolerance
    compared = windows = 0
    for x, t in zip(targets, result.targets, strict=True):
        assert t.reachable
        for f in range(3):
            jr = t.joints[f]
            compared += assert_windows_agree(
                lengths, x, jr, -math.pi, math.pi, res[arm.joint_names[f]], tol
            )
            gaps = len(intervals_closed(lengths, x, f, -math.pi, math.pi))
            windows += gaps > 0 and jr.stranded_length < 2 * math.pi - 1e-9
    assert compared > 12 * 3 * 3000
    assert windows > 12  # windows the 12-angle grid alone would not see
    assert result.check.ok


def revolute(name: str, parent: str, child: str, xyz: str, axis: str, lo: float, hi: float) -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>'
        f'<limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/></joint>'
    )


NON_REDUNDANT = (
    '<robot name="yaw_pitch_pitch">'
    + "".join(f'<link name="{n}"/>' for n in ("base", "l1", "l2", "l3", "tip"))
    + revolute("yaw", "base", "l1", "0 0 0.1", "0 0 1", -2.5, 2.5)
    + revolute("shoulder", "l1", "l2", "0 0 0.05", "0 1 0", -1.0, 1.0)
    + revolute("elbow", "l2", "l3", "0.3 0 0", "0 1 0", 0.2, 2.0)
    + '<joint name="fixed_tip" type="fixed"><parent link="l3"/><child link="tip"/>'
    '<origin xyz="0.25 0 0"/></joint></robot>'
)


def test_a_non_redundant_arm_reports_its_narrow_base_band(tmp_path) -> None:
    """A yaw-pitch-pitch arm reaches a point only with its yaw at the point's bearing (to
    within the tolerance over the distance): locking the yaw strands the target everywhere but
    a narrow band there, which the result reports instead of calling the whole range lost."""
    path = tmp_path / "ypp.urdf"
    path.write_text(NON_REDUNDANT)
    arm = load_arm(path, task="position")
    target = np.array([0.3, 0.2, 0.2])
    result = reach_targets(
        arm, [target], settings=ReachSettings(angles=12, bisections=6), constraints=UNCONSTRAINED
    )
    t = result.targets[0]
    assert t.reachable and result.check.ok
    yaw = t.joints[0]
    bearing = math.atan2(target[1], target[0])
    res = result.angle_resolution()["yaw"]
    assert len(yaw.intervals) == 2  # everything below and above the band
    (lo0, hi0), (lo1, hi1) = yaw.intervals
    assert lo0 == -2.5 and hi1 == 2.5
    band = 1e-4 / math.hypot(target[0], target[1])  # the IK tolerance over the distance
    assert bearing - band - res <= hi0 <= bearing + res
    assert bearing - res <= lo1 <= bearing + band + res
    assert yaw.reachable[np.argmin(np.abs(yaw.angles - bearing))]


def kr6_urdf() -> str:
    """The KUKA KR6 R900 sixx's kinematics (kuka_experimental's kr6r900sixx_macro.xacro),
    without its meshes."""
    d = math.pi / 180
    joints = [
        ("joint_a1", "0 0 0.400", "0 0 -1", 170, 170),
        ("joint_a2", "0.025 0 0", "0 1 0", 190, 45),
        ("joint_a3", "0.455 0 0", "0 1 0", 120, 156),
        ("joint_a4", "0 0 0.035", "-1 0 0", 185, 185),
        ("joint_a5", "0.420 0 0", "0 1 0", 120, 120),
        ("joint_a6", "0.080 0 0", "-1 0 0", 350, 350),
    ]
    links = ["base_link", *[f"link_{i}" for i in range(1, 7)], "tool0"]
    text = '<robot name="kr6r900sixx">' + "".join(f'<link name="{n}"/>' for n in links)
    for i, (name, xyz, axis, lo, hi) in enumerate(joints):
        text += revolute(name, links[i], links[i + 1], xyz, axis, -lo * d, hi * d)
    return (
        text + '<joint name="tool" type="fixed"><parent link="link_6"/><child link="tool0"/>'
        f'<origin xyz="0 0 0" rpy="0 {90 * d} 0"/></joint></robot>'
    )


def test_the_kr6_base_window_its_healthy_witness_shows_is_reported(tmp_path) -> None:
    """The KR6 reaching (0.5, 0, 0.3) with its base locked: only |a1| < ~0.16 rad works (the
    wrist's 8 cm offset over 0.5 m), a window between two of the 12 grid angles. The healthy
    witness has a1 in it, so the window is reported, with ends to the stated resolution."""
    path = tmp_path / "kr6.urdf"
    path.write_text(kr6_urdf())
    arm = load_arm(path, tip="tool0", task="position")
    result = reach_targets(arm, [[0.5, 0.0, 0.3]], constraints=UNCONSTRAINED)
    t = result.targets[0]
    assert t.reachable and result.check.ok and abs(t.witness[0]) < 0.16
    a1 = t.joints[0]
    (lo0, hi0), (lo1, hi1) = a1.intervals
    res = result.angle_resolution()["joint_a1"]
    assert (lo0, hi1) == (arm.kin.lower[0], arm.kin.upper[0])
    assert -0.17 <= hi0 <= -0.15 and 0.15 <= lo1 <= 0.17 and res < 0.01
    assert a1.verdicts == ("search", "search")  # 0.5 m is well within the bound's reach


@pytest.mark.slow
def test_healthy_in_ranges_keeps_the_healthy_arm_inside_the_lock_ranges() -> None:
    """With ``healthy_in_ranges`` the healthy witness lies in the box C_A (the arm works inside
    the artificial limits before a failure); without it, it need not."""
    arm = load_arm("planar_3r")
    angles = np.random.default_rng(3).uniform([0.0, 0.5, -1.0], [0.6, 1.5, 0.0], size=(12, 3))
    targets = np.array([arm.tip_pose(q)[1][:2] for q in angles])  # reachable inside the box
    lock = {"joint1": (0.0, 0.6), "joint2": (0.5, 1.5), "joint3": (-1.0, 0.0)}
    cfg = ReachSettings(angles=3, bisections=1, starts=16)
    free = reach_targets(arm, targets, lock=lock, settings=cfg, constraints=UNCONSTRAINED)
    inside = reach_targets(
        arm, targets, lock=lock, settings=cfg, constraints=UNCONSTRAINED, healthy_in_ranges=True
    )
    lo, hi = np.array([v[0] for v in lock.values()]), np.array([v[1] for v in lock.values()])

    def in_box(t) -> bool:
        return bool(np.all((t.witness >= lo - 1e-9) & (t.witness <= hi + 1e-9)))

    assert inside.to_dict()["healthy_in_lock_ranges"] and not free.healthy_in_ranges
    assert inside.reachable_count == len(targets)  # each has a pose in the box
    assert all(in_box(t) for t in inside.targets)
    assert not all(in_box(t) for t in free.targets if t.reachable)
