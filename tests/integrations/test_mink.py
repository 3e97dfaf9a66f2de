"""ftarm's fault tolerance as a mink task and limit: gradients against finite differences, the
MuJoCo model against Pinocchio, wrong models, and real solves that agree with pink's."""

from __future__ import annotations

import numpy as np
import pytest

mink = pytest.importorskip("mink")
mujoco = pytest.importorskip("mujoco")
pytest.importorskip("daqp")

from ik_circle import (  # noqa: E402
    BEST,
    FAULT_TOLERANCE_COST,
    circle,
    follow_mink,
    follow_pink,
)

import ftarm  # noqa: E402
from ftarm.arm.registry import get_spec  # noqa: E402
from ftarm.exceptions import FrameNotFoundError, JointNotFoundError, ModelError  # noqa: E402
from ftarm.integrations.mink import (  # noqa: E402
    FaultToleranceBarrier,
    FaultToleranceTask,
    mujoco_model_from_urdf,
)

TIP = "panda_hand_tcp"


@pytest.fixture(scope="module")
def model():
    return mujoco_model_from_urdf(get_spec("panda").urdf)


@pytest.fixture(scope="module")
def arm():
    return ftarm.load_arm("panda")


def _configuration(model, q7, fingers=(0.01, 0.02)):
    return mink.Configuration(model, np.concatenate([q7, fingers]))


def _finite_difference(model, q, f, h=1e-6):
    """d f / d q along each tangent direction (all joints are hinges or slides: q + h e_j)."""
    out = []
    for j in range(model.nv):
        dq = np.zeros(model.nq)
        dq[j] = h
        plus = f(mink.Configuration(model, q + dq))
        minus = f(mink.Configuration(model, q - dq))
        out.append((plus - minus) / (2 * h))
    return np.array(out).T


def test_the_mujoco_panda_is_pinocchios(model, arm) -> None:
    """The URDF read by MuJoCo gives Pinocchio's worst case at the same pose."""
    assert model.nq == model.nv == 9
    ft = FaultToleranceTask(TIP)
    for q7 in arm.sample(3, seed=2):
        measured = ft.measure(_configuration(model, q7))
        exact = float(ftarm.fault_tolerance(arm.jacobian(q7)).worst_case)
        assert measured.worst_case == pytest.approx(exact, rel=1e-9)


@pytest.mark.parametrize("task", ["pose", "position"])
def test_the_task_jacobian_is_the_finite_difference_of_its_error(model, arm, task) -> None:
    ft = FaultToleranceTask(TIP, task=task)
    for q7 in arm.sample(3, seed=7):
        conf = _configuration(model, q7)
        analytic = ft.compute_jacobian(conf)
        numeric = _finite_difference(model, conf.q, ft.compute_error)
        assert analytic.shape == (1, model.nv)
        np.testing.assert_allclose(analytic, numeric, atol=1e-6)
        assert np.abs(analytic).max() > 1e-4
        assert np.all(analytic[0, 7:] == 0.0)  # the fingers are left alone


def test_the_barrier_jacobian_is_the_finite_difference_of_its_rows(model, arm) -> None:
    """One row per locked joint: h_f = fsigma_m - floor, its Jacobian by finite differences."""
    barrier = FaultToleranceBarrier(TIP, 0.01, gain=2.0)
    for q7 in arm.sample(3, seed=13):
        conf = _configuration(model, q7)
        h = barrier.compute_barrier(conf)
        exact = float(ftarm.fault_tolerance(arm.jacobian(q7)).worst_case)
        assert h.shape == (7,) and h.min() + 0.01 == pytest.approx(exact, rel=1e-9)
        numeric = _finite_difference(model, conf.q, barrier.compute_barrier)
        np.testing.assert_allclose(barrier.compute_jacobian(conf), numeric, atol=1e-6)
        assert np.all(barrier.compute_jacobian(conf)[:, 7:] == 0.0)
        G, bound = barrier.compute_qp_inequalities(conf, 0.05)
        np.testing.assert_array_equal(G, -barrier.compute_jacobian(conf))
        np.testing.assert_allclose(bound, 2.0 * 0.05 * h)


#: A four-joint arm in MJCF: a site and a body at the same tip point.
FOUR_JOINTS = """<mujoco><worldbody>{base}<body name="b1"><joint name="j1" axis="0 0 1"/>
<geom size="0.05" mass="1"/><body name="b2" pos="0.1 0 0.3"><joint name="j2" axis="0 1 0"/>
<geom size="0.05" mass="1"/><body name="b3" pos="0.3 0 0"><joint name="j3" axis="0 1 0"/>
<geom size="0.05" mass="1"/><body name="b4" pos="0.3 0.1 0"><joint name="j4" axis="0 0 1"/>
<geom size="0.05" mass="1"/><site name="tip" pos="0.2 0 0.1"/><body name="b5" pos="0.2 0 0.1"/>
</body></body></body></body>{end}</worldbody></mujoco>"""


def test_a_site_tip_gives_the_same_measure_as_a_body() -> None:
    four = mujoco.MjModel.from_xml_string(FOUR_JOINTS.format(base="", end=""))
    q = np.array([0.3, 0.4, -0.7, 0.5])
    site = FaultToleranceTask("tip", task="position").measure(mink.Configuration(four, q))
    body = FaultToleranceTask("b5", task="position").measure(mink.Configuration(four, q))
    assert site.value > 0
    assert site.value == pytest.approx(body.value, rel=1e-12)
    with pytest.raises(ModelError, match="more joints than rows"):
        FaultToleranceTask("tip").measure(mink.Configuration(four, q))


@pytest.mark.parametrize(
    ("kwargs", "error", "words"),
    [
        ({"tip": "panda_hand_tpc"}, FrameNotFoundError, "did you mean 'panda_hand_tcp'"),
        ({"joints": ["panda_joint1", "panda_jiont2"]}, JointNotFoundError, "panda_jiont2"),
        ({"joints": ["panda_finger_joint1"]}, JointNotFoundError, "not on the chain"),
    ],
)
def test_a_wrong_model_raises_one_line_and_leaves_the_configuration(
    model, kwargs, error, words
) -> None:
    tip = kwargs.pop("tip", TIP)
    conf = _configuration(model, BEST)
    before = conf.q.copy()
    hold = mink.FrameTask(TIP, "body", position_cost=1.0, orientation_cost=1.0)
    hold.set_target_from_configuration(conf)
    with pytest.raises(error, match=words) as caught:
        mink.solve_ik(conf, [hold, FaultToleranceTask(tip, **kwargs)], 0.01, solver="daqp")
    assert "\n" not in str(caught.value)
    np.testing.assert_array_equal(conf.q, before)


def test_a_free_joint_needs_the_arm_joints_named() -> None:
    base = '<body name="base"><freejoint name="float"/><geom size="0.1" mass="1"/>'
    floating = mujoco.MjModel.from_xml_string(FOUR_JOINTS.format(base=base, end="</body>"))
    fixed = mujoco.MjModel.from_xml_string(FOUR_JOINTS.format(base="", end=""))
    arm_q = np.array([0.3, 0.4, -0.7, 0.5])
    conf = mink.Configuration(floating, np.concatenate([[0.1, 0.2, 0.3, 1, 0, 0, 0], arm_q]))
    with pytest.raises(ModelError, match="floating base"):
        FaultToleranceTask("tip", task="position").compute_error(conf)
    named = FaultToleranceTask("tip", task="position", joints=["j1", "j2", "j3", "j4"])
    row = named.compute_jacobian(conf)
    assert row.shape == (1, floating.nv) and np.all(row[0, :6] == 0.0)
    alone = FaultToleranceTask("tip", task="position").measure(mink.Configuration(fixed, arm_q))
    assert named.measure(conf).value == pytest.approx(alone.value, rel=1e-12)


@pytest.fixture(scope="module")
def velocities():
    """The URDF's velocity limits, which pink applies by default."""
    pin = pytest.importorskip("pinocchio")
    urdf = pin.buildModelFromUrdf(str(get_spec("panda").urdf))
    return {
        str(urdf.names[i]): float(urdf.velocityLimit[urdf.joints[i].idx_v])
        for i in range(1, urdf.njoints)
    }


@pytest.mark.slow
@pytest.mark.parametrize("waypoints", [100, 200, 201, 400])
def test_mink_keeps_the_circle_as_pink_does(model, velocities, arm, waypoints) -> None:
    """The same task in both libraries (follow_path's steps), measured densely: mink's task
    tracks within 1 mm and doubles the plain motion's smallest worst case away from the
    crossings, and mink and pink agree within 5 % on that minimum and on the mean."""
    pytest.importorskip("pink")
    pin = pytest.importorskip("pinocchio")
    from ftarm.integrations.circle import dense_worst_case, outside
    from ftarm.integrations.pink import FaultToleranceTask as PinkTask

    path = circle(arm, waypoints)
    plain = follow_mink(model, velocities, arm, path, [])
    kept = follow_mink(model, velocities, arm, path, [FaultToleranceTask(TIP, cost=0.01)])
    urdf = pin.buildModelFromUrdf(str(get_spec("panda").urdf))
    by_pink = follow_pink(urdf, arm, path, [PinkTask(TIP, cost=FAULT_TOLERANCE_COST)])
    dense = {
        k: dense_worst_case(arm, r.Q)
        for k, r in (("plain", plain), ("kept", kept), ("pink", by_pink))
    }
    away = {k: float(outside(v, path).min()) for k, v in dense.items()}
    assert kept.error.max() <= 1e-3
    assert away["kept"] >= 2 * away["plain"]
    assert away["kept"] == pytest.approx(away["pink"], rel=0.05)
    assert dense["kept"].mean() == pytest.approx(dense["pink"].mean(), rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("margins", [False, True])
def test_mink_keeps_what_the_yz_circle_allows_as_pink_does(model, velocities, arm, margins) -> None:
    """The README's circle in the yz plane, where no crossing is forced (test_pink.py), at
    cost 0.1, bare and within ftarm's default limit margins (the arm joints' ranges narrowed in
    a copy of the MuJoCo model): mink tracks within 1 mm and keeps pink's smallest worst case
    and mean within 5 %."""
    import copy

    from ftarm.cell.constraints import Constraints, resolve
    from ftarm.integrations.circle import dense_worst_case, start_circle
    from ftarm.integrations.pink import follow_path

    bounds, narrowed = None, model
    if margins:
        resolved = resolve(arm, Constraints())
        bounds = (resolved.lower, resolved.upper)
        narrowed = copy.deepcopy(model)
        for name, low, high in zip(arm.joint_names, *bounds, strict=True):
            narrowed.jnt_range[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)] = (
                low,
                high,
            )
    path = start_circle(arm, "yz", 200)
    kept = follow_mink(narrowed, velocities, arm, path, [FaultToleranceTask(TIP, cost=0.1)])
    by_pink = dense_worst_case(arm, follow_path(arm, path, BEST, cost=0.1, bounds=bounds))
    by_mink = dense_worst_case(arm, kept.Q)
    assert kept.error.max() <= 1e-3
    assert by_mink.min() == pytest.approx(by_pink.min(), rel=0.05)
    assert by_mink.mean() == pytest.approx(by_pink.mean(), rel=0.05)
    assert by_mink.min() >= 1.8 * 0.0319  # the plain motion's smallest worst case


@pytest.mark.slow
def test_the_barrier_keeps_the_worst_case_above_its_floor(model, arm) -> None:
    """A slow posture task pulls the arm to the 'ready' pose, where the worst case is 0."""
    floor = 0.05
    ready = np.concatenate([arm.pose("ready"), [0.0, 0.0]])
    lows = {}
    for label, extra in (("alone", []), ("barrier", [FaultToleranceBarrier(TIP, floor)])):
        conf = _configuration(model, BEST, fingers=(0.0, 0.0))
        posture = mink.PostureTask(model, cost=1.0, gain=0.02)
        posture.set_target(ready)
        limits = [mink.ConfigurationLimit(model), *extra]
        worst = []
        for _ in range(400):
            v = mink.solve_ik(conf, [posture], 0.01, solver="daqp", limits=limits)
            conf.integrate_inplace(v, 0.01)
            worst.append(float(ftarm.fault_tolerance(arm.jacobian(conf.q[:7])).worst_case))
        lows[label] = min(worst)
    assert lows["alone"] < 0.2 * floor
    assert lows["barrier"] >= floor


@pytest.mark.slow
def test_mink_and_pink_barriers_agree_along_the_circle(model, velocities, arm) -> None:
    """The same barrier in both libraries at 200 waypoints: both hold the floor between the
    waypoints and leave the path by the same amount, within 5 %."""
    pin = pytest.importorskip("pinocchio")
    from ftarm.integrations.circle import dense_worst_case
    from ftarm.integrations.pink import FaultToleranceBarrier as PinkBarrier

    path = circle(arm)
    by_mink = follow_mink(model, velocities, arm, path, [], [FaultToleranceBarrier(TIP, 0.001)])
    urdf = pin.buildModelFromUrdf(str(get_spec("panda").urdf))
    by_pink = follow_pink(urdf, arm, path, [], [PinkBarrier(TIP, 0.001)])
    lows = [float(dense_worst_case(arm, run.Q).min()) for run in (by_mink, by_pink)]
    assert min(lows) >= 0.001
    assert lows[0] == pytest.approx(lows[1], rel=0.05)
    assert by_mink.error.max() == pytest.approx(by_pink.error.max(), rel=0.05)
    assert by_mink.worst.mean() == pytest.approx(by_pink.worst.mean(), rel=0.05)


@pytest.mark.slow
def test_the_module_example_runs() -> None:
    import textwrap

    import ftarm.integrations.mink as module

    code = textwrap.dedent(module.__doc__.split(")::\n\n", 1)[1])
    exec(compile(code, "ftarm.integrations.mink", "exec"), {})
