"""ftarm's fault tolerance as a pink task and barrier: gradients against finite differences,
wrong models, and real solves along the README's circle."""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

pink = pytest.importorskip("pink")
pin = pytest.importorskip("pinocchio")
pytest.importorskip("daqp")

from ik_circle import BEST, circle, follow_pink  # noqa: E402

import ftarm  # noqa: E402
from ftarm.arm.ik import tip_errors  # noqa: E402
from ftarm.arm.registry import get_spec  # noqa: E402
from ftarm.exceptions import FrameNotFoundError, JointNotFoundError, ModelError  # noqa: E402
from ftarm.integrations.circle import dense_worst_case, outside, start_circle  # noqa: E402
from ftarm.integrations.pink import (  # noqa: E402
    FAULT_TOLERANCE_COST,
    FaultToleranceBarrier,
    FaultToleranceTask,
    follow_path,
)

TIP = "panda_hand_tcp"


@pytest.fixture(scope="module")
def model():
    return pin.buildModelFromUrdf(str(get_spec("panda").urdf))


@pytest.fixture(scope="module")
def arm():
    return ftarm.load_arm("panda")


def _configuration(model, q7, fingers=(0.01, 0.02)):
    q = np.concatenate([q7, fingers])
    return pink.Configuration(model, model.createData(), q)


def _finite_difference(model, q, f, h=1e-6):
    """d f / d q along each tangent direction, by central differences with pin.integrate."""
    out = []
    for j in range(model.nv):
        dv = np.zeros(model.nv)
        dv[j] = h
        plus = f(pink.Configuration(model, model.createData(), pin.integrate(model, q, dv)))
        minus = f(pink.Configuration(model, model.createData(), pin.integrate(model, q, -dv)))
        out.append((plus - minus) / (2 * h))
    return np.array(out).T


def test_import_ftarm_loads_neither_pink_nor_mink() -> None:
    code = (
        "import sys, ftarm, ftarm.integrations; "
        "assert 'pink' not in sys.modules and 'mink' not in sys.modules and "
        "'mujoco' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("task", ["pose", "position"])
def test_the_task_jacobian_is_the_finite_difference_of_its_error(model, arm, task) -> None:
    rng = np.random.default_rng(3)
    ft = FaultToleranceTask(TIP, task=task)
    for q7 in arm.sample(3, seed=int(rng.integers(100))):
        conf = _configuration(model, q7)
        analytic = ft.compute_jacobian(conf)
        numeric = _finite_difference(model, conf.q, ft.compute_error)
        assert analytic.shape == (1, model.nv)
        np.testing.assert_allclose(analytic, numeric, atol=1e-6)
        assert np.abs(analytic).max() > 1e-4  # something to compare
        assert np.all(analytic[0, 7:] == 0.0)  # the fingers are left alone


def test_the_barrier_jacobian_is_the_finite_difference_of_its_rows(model, arm) -> None:
    """One row per locked joint: h_f = fsigma_m - floor, its Jacobian by finite differences."""
    barrier = FaultToleranceBarrier(TIP, 0.01)
    for q7 in arm.sample(3, seed=11):
        conf = _configuration(model, q7)
        h = barrier.compute_barrier(conf)
        assert h.shape == (7,) and barrier.dim == 7 and barrier.gain.shape == (7,)
        exact = float(ftarm.fault_tolerance(arm.jacobian(q7)).worst_case)
        assert h.min() + 0.01 == pytest.approx(exact, rel=1e-9)
        analytic = barrier.compute_jacobian(conf)
        numeric = _finite_difference(model, conf.q, barrier.compute_barrier)
        assert analytic.shape == (7, model.nv)
        np.testing.assert_allclose(analytic, numeric, atol=1e-6)
        assert np.abs(analytic).max() > 1e-4
        assert np.all(analytic[:, 7:] == 0.0)  # the fingers are left alone
        G, bound = barrier.compute_qp_inequalities(conf, 0.05)
        np.testing.assert_allclose(G, -analytic / 0.05)
        np.testing.assert_allclose(bound, h)  # gain 1


def test_the_smoothed_measure_is_a_close_lower_bound_of_the_worst_case(model, arm) -> None:
    ft = FaultToleranceTask(TIP)
    for q7 in arm.sample(5, seed=5):
        measured = ft.measure(_configuration(model, q7))
        exact = float(ftarm.fault_tolerance(arm.jacobian(q7)).worst_case)
        assert measured.worst_case == pytest.approx(exact, rel=1e-9)
        assert exact * 7 ** (-1 / 60) - 1e-12 <= measured.value <= exact + 1e-12


def test_a_floating_base_needs_the_arm_joints_named(arm) -> None:
    floating = pin.buildModelFromUrdf(str(get_spec("panda").urdf), pin.JointModelFreeFlyer())
    q = pin.neutral(floating)
    q[7:14] = BEST
    conf = pink.Configuration(floating, floating.createData(), q)
    with pytest.raises(ModelError, match="floating base"):
        FaultToleranceTask(TIP).compute_error(conf)
    named = FaultToleranceTask(TIP, joints=[f"panda_joint{i}" for i in range(1, 8)])
    numeric = _finite_difference(floating, q, named.compute_error)
    np.testing.assert_allclose(named.compute_jacobian(conf), numeric, atol=1e-6)
    exact = float(ftarm.fault_tolerance(arm.jacobian(BEST)).worst_case)
    assert named.measure(conf).worst_case == pytest.approx(exact, rel=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "error", "words"),
    [
        ({"tip": "panda_hand_tpc"}, FrameNotFoundError, "did you mean 'panda_hand_tcp'"),
        ({"joints": ["panda_joint1", "panda_jiont2"]}, JointNotFoundError, "panda_jiont2"),
        ({"joints": ["panda_finger_joint1"]}, JointNotFoundError, "not on the chain"),
        ({"joints": ["panda_joint1", "panda_joint2"]}, ModelError, "more joints than rows"),
    ],
)
def test_a_wrong_model_raises_one_line_and_leaves_the_configuration(
    model,
    kwargs,
    error,
    words,
) -> None:
    tip = kwargs.pop("tip", TIP)
    conf = _configuration(model, BEST)
    before = conf.q.copy()
    hold = pink.FrameTask(TIP, position_cost=1.0, orientation_cost=1.0)
    hold.set_target_from_configuration(conf)
    with pytest.raises(error, match=words) as caught:
        pink.solve_ik(conf, [hold, FaultToleranceTask(tip, **kwargs)], 0.01, solver="daqp")
    assert "\n" not in str(caught.value)
    np.testing.assert_array_equal(conf.q, before)


def test_the_tests_follow_the_library_costs() -> None:
    import ik_circle as costs

    from ftarm.integrations import pink as integration

    assert costs.TRACK_COST == integration.TRACKING_COST
    assert costs.DAMPING_COST == integration.DAMPING_COST
    assert costs.FAULT_TOLERANCE_COST == integration.FAULT_TOLERANCE_COST


@pytest.mark.slow
@pytest.mark.parametrize("waypoints", [100, 200, 201, 400])
def test_the_task_keeps_the_circle_twice_as_fault_tolerant_at_every_rate(arm, waypoints) -> None:
    """follow_path (what ``ftarm plan --ik pink`` runs) with and without the task, from the
    same start at the same rate, measured densely (10 poses per step): both track within 1 mm,
    and away from the two crossings, where no motion on the arm's stretch of self-motion keeps
    the worst case above 0 (bench_pink_crossings.py), the task's smallest worst case is at
    least twice the plain motion's (2.3 to 2.4 times; bench_pink_circle.py) and its mean
    higher."""
    path = circle(arm, waypoints)
    away, mean = {}, {}
    for label, cost in (("plain", None), ("kept", FAULT_TOLERANCE_COST)):
        Q = follow_path(arm, path, BEST, cost=cost)
        _, error, _ = tip_errors(arm, path.goals, Q)
        assert error.max() <= 1e-3, label
        dense = dense_worst_case(arm, Q)
        away[label] = float(outside(dense, path).min())
        mean[label] = float(dense.mean())
    assert away["kept"] >= 2 * away["plain"]
    assert mean["kept"] >= 1.01 * mean["plain"]


#: The largest worst case on the yz circle's stretch of self-motion at its lowest, near 4.1 s
#: (``bench_pink_crossings.py --plane yz --window 0 10 --dt 0.25 --arc 0.005``, with and
#: without ``--margins``): no motion that stays on the stretch keeps more.
YZ_STRETCH_LOWEST = 0.0583


@pytest.mark.slow
@pytest.mark.parametrize("margins", [False, True])
def test_where_no_crossing_is_forced_a_stronger_task_keeps_what_the_path_allows(
    arm, margins
) -> None:
    """The README's circle turned into the yz plane (the same start): the stretch of
    self-motion never closes, and the plain motion itself stays fault tolerant (0.0319 at its
    lowest, so no crossing is forced). No motion on the stretch keeps more than 0.0583, 1.83
    times the plain motion's, so the issue's 2x cannot be shown on this circle; at cost 0.1 the
    task keeps 0.0580, within 1 % of that, tracking within 0.11 mm (at the default cost 0.01
    it keeps 0.0324; ``bench_pink_circle.py --plane yz --crossings [--cost 0.1]``)."""
    from ftarm.cell.constraints import Constraints, resolve

    bounds = None
    if margins:
        resolved = resolve(arm, Constraints())
        bounds = (resolved.lower, resolved.upper)
    path = start_circle(arm, "yz", 200)
    low = {}
    for label, cost in (("plain", None), ("kept", 0.1)):
        Q = follow_path(arm, path, BEST, cost=cost, bounds=bounds)
        _, error, _ = tip_errors(arm, path.goals, Q)
        assert error.max() <= 1e-3, label
        low[label] = float(dense_worst_case(arm, Q).min())
    assert low["plain"] > 0.03
    assert 0.99 * YZ_STRETCH_LOWEST <= low["kept"] <= YZ_STRETCH_LOWEST
    assert low["kept"] >= 1.8 * low["plain"]


@pytest.mark.slow
def test_the_task_on_the_whole_urdf_leaves_the_fingers_and_agrees(model, arm) -> None:
    """The same circle on the URDF's own model (fingers included): the same motion."""
    path = circle(arm)
    task = FaultToleranceTask(TIP, cost=FAULT_TOLERANCE_COST)
    on_urdf = follow_pink(model, arm, path, [task]).worst
    Q = follow_path(arm, path, BEST)
    by_library = ftarm.fault_tolerance(arm.jacobians(Q[1:], method="direct")).worst_case
    np.testing.assert_allclose(on_urdf, by_library, rtol=1e-6, atol=1e-9)


@pytest.mark.slow
def test_plan_ik_pink_is_the_library(arm, capsys) -> None:
    from cli_helpers import run_json

    from ftarm.failure.plan import PlanSettings
    from ftarm.integrations.plan import plan_with_pink

    start = ",".join(repr(float(v)) for v in BEST)
    args = ["plan", "panda", "--path", "circle", "--size", "0.05", "--waypoints", "200"]
    args += ["--start", start, "--failure-times", "1", "--limit-margin", "0", "--ik", "pink"]
    payload = run_json(capsys, *args, "--json")
    from ftarm.cell.constraints import Constraints

    result = plan_with_pink(
        arm,
        circle(arm),
        BEST,
        settings=PlanSettings(failure_times=1),
        constraints=Constraints(limit_margin=0.0),
    )
    np.testing.assert_allclose(payload["planned"]["worst_case"], result.planned.worst_case)
    assert payload["planned"]["worst_case_min"] >= 2 * payload["minimum_norm"]["worst_case_min"]


@pytest.mark.slow
def test_the_barrier_keeps_the_worst_case_above_its_floor(model, arm) -> None:
    """A slow posture task pulls the arm to the Panda's 'ready' pose, where the worst case is
    0: alone it gets there; with the barrier the worst case stays above the floor."""
    floor = 0.05
    ready = np.concatenate([arm.pose("ready"), [0.0, 0.0]])
    lows = {}
    for label, barriers in (("alone", []), ("barrier", [FaultToleranceBarrier(TIP, floor)])):
        conf = _configuration(model, BEST, fingers=(0.0, 0.0))
        posture = pink.tasks.PostureTask(cost=1.0, gain=0.02)
        posture.set_target(ready)
        worst = []
        for _ in range(400):
            v = pink.solve_ik(conf, [posture], 0.01, solver="daqp", barriers=barriers)
            conf.integrate_inplace(v, 0.01)
            worst.append(float(ftarm.fault_tolerance(arm.jacobian(conf.q[:7])).worst_case))
        lows[label] = min(worst)
    assert lows["alone"] < 0.2 * floor
    assert lows["barrier"] >= floor


@pytest.mark.slow
@pytest.mark.parametrize("waypoints", [100, 200, 201, 400])
def test_the_barrier_holds_its_floor_densely_along_the_circle(arm, waypoints) -> None:
    """At every rate the worst case stays above the floor between the waypoints too. Near
    t = 2.07 s the stretch of self-motion the arm is on closes (bench_pink_crossings.py): no
    motion on it follows the circle above any floor, so pink keeps the floor and leaves the
    path (the barrier is a constraint, the tracking a cost). One barrier row on the smoothed
    bound stepped below the floor at 100 and 400 waypoints."""
    path = circle(arm, waypoints)
    Q = follow_path(arm, path, BEST, floor=0.001)
    assert dense_worst_case(arm, Q).min() >= 0.001
    _, error, _ = tip_errors(arm, path.goals, Q)
    before = path.time < 1.7
    assert error[before].max() <= 1e-3  # it follows the path while the path allows it
    assert error.max() > 0.01


def _example(module) -> str:
    """The literal block after ``Example (...)::`` in a module's docstring."""
    return textwrap.dedent(module.__doc__.split(")::\n\n", 1)[1])


@pytest.mark.slow
def test_the_module_example_runs() -> None:
    import ftarm.integrations.pink as module

    exec(compile(_example(module), "ftarm.integrations.pink", "exec"), {})


@pytest.mark.slow
def test_the_readme_example_runs_and_holds_the_tip(capsys) -> None:
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    code = re.search(r"## Inside pink and mink.*?```py\n(.*?)```", readme, re.S).group(1)
    exec(compile(code, "README.md", "exec"), {})
    numbers = re.search(r"worst case (\S+) -> (\S+), tip moved (\S+) mm", capsys.readouterr().out)
    before, after, moved = (float(v) for v in numbers.groups())
    assert after > 2 * before and after >= 0.002
    assert moved < 1.0


@pytest.mark.parametrize(
    ("make", "parameter"),
    [
        (lambda: FaultToleranceTask(TIP, cost=-1.0), "cost"),
        (lambda: FaultToleranceTask(TIP, joints="panda_joint1"), "joints"),
        (lambda: FaultToleranceTask(TIP, joints=["panda_joint1", "panda_joint1"]), "joints"),
        (lambda: FaultToleranceTask(TIP, task="xyz"), None),
        (lambda: FaultToleranceBarrier(TIP, -0.1), "floor"),
        (lambda: FaultToleranceBarrier(TIP, float("nan")), "floor"),
        (lambda: FaultToleranceBarrier(TIP, 0.01, gain=0.0), "gain"),
    ],
)
def test_bad_settings_fail_at_construction(make, parameter) -> None:
    from ftarm.exceptions import InvalidInputError

    with pytest.raises(InvalidInputError) as caught:
        make()
    if parameter is not None:
        assert caught.value.parameter == parameter
