"""A claim means what it says: collisions checked on the geometry given with a Pinocchio model,
and "not checked" (never "clear") for an arm without collision geometry."""

from __future__ import annotations

import pinocchio as pin
import pytest

from ftarm.arm.arm import Arm, load_arm
from ftarm.arm.registry import get_spec
from ftarm.audit.audit import audit_pose
from ftarm.cell.collision import arm_collision_model, collision_model, has_geometry_source
from ftarm.cell.constraints import NOT_CHECKED, Constraints, resolve
from ftarm.cell.obstacles import default_cell
from ftarm.exceptions import InvalidInputError
from ftarm.search.optimize import optimize_pose

SELF_COLLIDING = [0.737, -0.303, 1.314, -2.939, 0.172, 1.034, 1.145]  # link 1 meets a finger


@pytest.fixture(scope="module")
def wrapper():
    spec = get_spec("panda")
    return pin.RobotWrapper.BuildFromURDF(str(spec.urdf), [str(p) for p in spec.package_dirs])


@pytest.mark.parametrize("q", ["ready", SELF_COLLIDING])
def test_from_pinocchio_with_its_collision_model_measures_as_the_urdf(wrapper, q) -> None:
    spec = get_spec("panda")
    held = Arm.from_pinocchio(wrapper, spec.tip, fixed=dict(spec.fixed))
    assert held.kin.collision is not None and has_geometry_source(held.kin)
    urdf = load_arm("panda")
    qv = urdf.pose(q) if isinstance(q, str) else q
    options = Constraints(cell=default_cell("panda"), srdf=spec.srdf)
    mine, theirs = resolve(held, options), resolve(urdf, options)
    assert mine.checked and mine.model is not None and theirs.model is not None
    assert mine.model.pairs == theirs.model.pairs
    a, b = mine.report(held, qv), theirs.report(urdf, qv)
    assert a["min_distance"] == pytest.approx(b["min_distance"], abs=1e-9)
    assert a["closest_pair"] == b["closest_pair"]
    assert a["clearance_check"]["clear"] == b["clearance_check"]["clear"]
    assert a["constraints"]["collisions"] is True
    audit = audit_pose(held, qv, collisions=arm_collision_model(held, srdf=spec.srdf))
    assert audit.clearance is not None
    assert audit.clearance.min_distance == pytest.approx(b["min_distance"], abs=1e-9)


def test_a_wrapper_without_the_collision_model_infers_the_same_pairs(wrapper) -> None:
    """Without an SRDF the pairs come from MoveIt's rule, whose adjacent links are read from
    the model's frame tree (there is no URDF text): the same pairs as from the URDF."""
    spec = get_spec("panda")
    held = Arm.from_pinocchio(
        pin.buildModelFromUrdf(str(spec.urdf)), spec.tip, collision=wrapper.collision_model
    )
    cell = default_cell("panda")
    mine = arm_collision_model(held, cell=cell)
    theirs = collision_model(load_arm("panda").kin, cell, None)  # MoveIt's rule on the URDF
    assert mine.pair_source == theirs.pair_source == "inferred"
    assert mine.pairs == theirs.pairs


def test_collision_must_be_a_geometry_model() -> None:
    model = pin.buildModelFromUrdf(str(get_spec("panda").urdf))
    with pytest.raises(InvalidInputError, match=r"`collision` must be a pin\.GeometryModel"):
        Arm.from_pinocchio(model, "panda_hand_tcp", collision="meshes")


def test_without_collision_geometry_nothing_is_called_clear() -> None:
    spec = get_spec("panda")
    bare = Arm.from_pinocchio(pin.buildModelFromUrdf(str(spec.urdf)), spec.tip, task="position")
    active = resolve(bare, None)
    assert not active.checked and active.model is None and active.clearance is None
    assert active.describe()["collisions"] == NOT_CHECKED
    result = optimize_pose(bare, effort=0.02, seed=0)
    payload = result.to_dict()
    assert payload["constraints"]["collisions"] == NOT_CHECKED
    assert payload["clearance_check"]["clear"] is None
    assert payload["clearance_check"]["min_distance"] is None
    audit = audit_pose(bare, result.q)
    assert audit.clearance is None and audit.to_dict()["collisions"] == NOT_CHECKED


def test_the_collision_model_travels_with_a_portable_arm(wrapper) -> None:
    import pickle

    from ftarm.arm.portable import PortableArm

    held = Arm.from_pinocchio(wrapper, "panda_hand_tcp")
    back = pickle.loads(pickle.dumps(PortableArm.of(held))).build()
    assert back.kin.collision is not None and has_geometry_source(back.kin)
    assert resolve(back, None).checked
