"""The collision model: pairs from the SRDF or MoveIt's rule, distances, gradients, the report."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ftarm
from ftarm.arm.registry import get_spec
from ftarm.cell.collision import arm_collision_model, collision_model
from ftarm.cell.obstacles import DEFAULT_FLOOR, NO_CELL, cell_from_mapping, default_cell
from ftarm.exceptions import CollisionModelError

#: A Panda pose whose right finger is inside link 1 (found by sampling, see the test).
SELF_COLLIDING = [0.737, -0.303, 1.314, -2.939, 0.172, 1.034, 1.145]


@pytest.fixture(scope="module")
def panda():
    arm = ftarm.load_arm("panda")
    return arm, arm_collision_model(arm)


def table(z: float = 0.0):
    raw = {
        "obstacle": [{"name": "table", "type": "plane", "normal": [0, 0, 1], "position": [0, 0, z]}]
    }
    return cell_from_mapping(raw, source="test", base_dir=Path("."))


def test_panda_pairs_come_from_its_srdf(panda) -> None:
    arm, cm = panda
    info = cm.describe()
    assert info["pair_source"] == "srdf" and info["srdf"] == str(get_spec("panda").srdf)
    # 91 pairs of moving bodies, 47 of them disabled by the SRDF; 16 moving objects x the table
    assert info["self_pairs"] == 44 and info["disabled_pairs"] == 47 and info["cell_pairs"] == 16
    assert ("panda_link0", "table") not in cm.pairs  # fixed to the base: stands on the table
    assert ("panda_link1", "panda_link2") not in cm.pairs  # adjacent, disabled by the SRDF


def test_a_pose_known_to_collide_is_reported(panda) -> None:
    arm, cm = panda
    report = cm.check(SELF_COLLIDING)
    assert report.in_collision and report.min_distance < 0
    assert set(report.closest.pair) == {"panda_link1", "panda_rightfinger"}
    assert not cm.is_clear(np.array(SELF_COLLIDING), 0.0)
    down = arm.pose("ready")
    down[1], down[3] = 1.7, -0.3  # reaching forward and down: the fingers go into the table
    report = cm.check(down)
    assert report.in_collision and report.closest.pair[1] == "table"
    assert report.min_distance == pytest.approx(report.closest.point1[2])  # depth below z = 0
    ready = cm.check(arm.pose("ready"))
    assert not ready.in_collision and ready.min_distance > 0.1


def test_exact_report_matches_every_mesh_pair(panda) -> None:
    """The bounded search over pairs finds the same minimum as computing every mesh pair."""
    import pinocchio as pin

    arm, cm = panda
    for q in arm.sample(24, seed=5):
        report = cm.check(q)
        cm._place(q, cm.mesh, cm.mesh_data)
        pin.computeDistances(cm.mesh, cm.mesh_data)
        d = np.array([r.min_distance for r in cm.mesh_data.distanceResults])
        if report.min_distance > 0:
            assert report.min_distance == pytest.approx(d.min(), abs=1e-9)
        hull, _ = cm.distances(q)
        assert np.all(hull <= d + 1e-7)  # a hull contains its mesh


def _fd(cm, q: np.ndarray, eps: float = 1e-4) -> np.ndarray:
    cols = []
    for j in range(len(q)):
        e = np.zeros(len(q))
        e[j] = eps
        cols.append((cm.distances(q + e)[0] - cm.distances(q - e)[0]) / (2 * eps))
    return np.array(cols).T


def test_distance_gradients_match_finite_differences(panda) -> None:
    arm, cm = panda
    for q in arm.sample(6, seed=11):
        d, grad = cm.distances(q, gradients=True)
        assert grad is not None and grad.shape == (cm.n_pairs, arm.n)
        assert np.allclose(grad, _fd(cm, q), atol=2e-5)


def test_distance_gradients_near_contact_and_for_the_plane(panda) -> None:
    arm, cm = panda
    # walk from the ready pose towards a self-colliding one until a pair is 1 mm away
    a, b = arm.pose("ready"), np.array(SELF_COLLIDING)
    for _ in range(50):
        mid = 0.5 * (a + b)
        if np.min(cm.distances(mid)[0]) > 1e-3:
            a = mid
        else:
            b = mid
    d, grad = cm.distances(a, gradients=True)
    assert 5e-4 < np.min(d) < 2e-3
    k = int(np.argmin(d))
    assert np.allclose(grad[k], _fd(cm, a)[k], atol=2e-5)
    # the table: the gradient of the lowest point's height
    down = arm.pose("ready")
    down[1] = 1.2
    d, grad = cm.distances(down, gradients=True)
    plane = [i for i, p in enumerate(cm.pairs) if p[1] == "table"]
    assert np.allclose(grad[plane], _fd(cm, down)[plane], atol=2e-5)
    assert np.any(np.abs(grad[plane]) > 0.1)


def test_broad_phase_skips_only_far_pairs(panda) -> None:
    arm, cm = panda
    q = arm.pose("ready")
    full, _ = cm.distances(q)
    near, _ = cm.distances(q, within=0.05)
    computed = np.isfinite(near)
    assert np.allclose(near[computed], full[computed])
    assert np.all(full[~computed] >= 0.05)
    assert 0 < computed.sum() < cm.n_pairs


def test_srdf_with_unknown_links_is_refused(tmp_path: Path) -> None:
    arm = ftarm.load_arm("panda")
    srdf = tmp_path / "bad.srdf"
    srdf.write_text(
        '<robot name="x"><disable_collisions link1="panda_link1" link2="panda_lnk2" '
        'reason="Adjacent"/></robot>',
        encoding="utf-8",
    )
    with pytest.raises(CollisionModelError, match="panda_lnk2") as info:
        collision_model(arm.kin, NO_CELL, srdf)
    assert info.value.names == ("panda_lnk2",) and "did you mean 'panda_link2'" in str(info.value)
    with pytest.raises(CollisionModelError, match="does not exist"):
        collision_model(arm.kin, NO_CELL, tmp_path / "missing.srdf")


TWO_LINK = """<robot name="two">
  <link name="base"><collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="a"><collision><origin xyz="0 0 0.3"/><geometry><box size="0.1 0.1 0.6"/></geometry>
  </collision></link>
  <link name="b"><collision><origin xyz="0 0 0.2"/><geometry><box size="0.1 0.1 0.4"/></geometry>
  </collision></link>
  <link name="c"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.05"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.6"/><axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="fix" type="fixed"><parent link="a"/><child link="c"/><origin xyz="0 0 0.6"/>
  </joint>
</robot>
"""


def test_without_srdf_moveit_rule_disables_adjacent_and_always_touching(tmp_path: Path) -> None:
    path = tmp_path / "two.urdf"
    path.write_text(TWO_LINK, encoding="utf-8")
    arm = ftarm.load_arm(path, tip="b")
    assert arm_collision_model(arm).cell is DEFAULT_FLOOR  # a URDF stands on the floor
    cm = arm_collision_model(arm, cell=NO_CELL)  # the self pairs only
    assert cm.pair_source == "inferred" and cm.cell.obstacles == ()
    # base-a and a-b are adjacent; c rides on a (same body), so a-c is never a pair; c holds
    # the joint j2 inside it, so b-c touch at every pose; base-b and base-c stay
    assert {tuple(sorted(p)) for p in cm.pairs} == {("b", "base"), ("base", "c")}
    assert cm.disabled == 3


def test_links_fixed_to_the_base_are_not_tested_against_the_cell() -> None:
    arm = ftarm.load_arm("panda")
    cm = collision_model(arm.kin, table(0.05), get_spec("panda").srdf)  # link0 is in it
    assert all(p[0] != "panda_link0" for p in cm.pairs if p[1] == "table")
    assert cm.check(arm.pose("ready")).min_distance > 0


@pytest.mark.parametrize("name", ["panda", "ur5", "z1", "tiago_arm", "planar_3r"])
def test_default_collision_models_build(name: str) -> None:
    arm = ftarm.load_arm(name)
    cm = arm_collision_model(arm)
    assert cm.cell == default_cell(name)
    report = cm.check(arm.pose("ready"))
    if name == "planar_3r":
        assert (
            cm.n_pairs == 0 and report.closest is None and report.to_dict()["min_distance"] is None
        )
    else:
        assert cm.n_pairs > 0 and report.closest is not None


def test_loading_the_same_arm_again_shares_its_collision_model() -> None:
    """Five loads of one URDF build one collision model, not five; another chain of the same
    file is another model, and the cache stays bounded."""
    from ftarm.cell import collision

    urdf = get_spec("planar_3r").urdf
    models = {id(collision_model(ftarm.load_arm(urdf).kin)) for _ in range(5)}
    assert len(models) == 1
    other = collision_model(ftarm.load_arm(urdf, joints=["joint1", "joint2"]).kin)
    assert id(other) not in models
    kin = ftarm.load_arm(urdf).kin
    for k in range(collision.MAX_MODELS + 3):
        table_at = table(-1.0 - 0.01 * k)  # another cell each time: another model
        collision_model(kin, table_at)
    assert len(collision._MODELS) <= collision.MAX_MODELS
