"""Synthesised arms: optimal at their nominal pose when loaded by Pinocchio alone, sensible
links, the DH chain against the lines, the realisability conditions, and the command line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from cli_helpers import assert_one_line_error, run, run_json

from ftarm.arm.arm import load_arm
from ftarm.designs.givens import givens_design
from ftarm.designs.paper import eq16_vt, eq23_vt
from ftarm.measures.locked import fault_tolerance
from ftarm.synthesis.builder import (
    COVERED,
    DesignTask,
    evaluate_design,
    make_design,
    reference_index,
    synthesize,
)
from ftarm.synthesis.dh import ZERO_LENGTH, chain_from_lines, dh_transform
from ftarm.synthesis.realisability import (
    Parametrisation,
    forced_sigma2,
    planar_lines,
    sign_vector,
    solve_optimal,
    task_jacobian,
    task_rows,
)
from ftarm.synthesis.writer import write_arm

#: Every (task, n) the issue names; (pose, 7) cannot reach the bound with revolute joints.
CASES = list(COVERED)

#: The best efficiency revolute joints reach for the 6-D task with 7 joints (docs/theory.md).
POSE7_BEST = 0.96990


def pinocchio_index(urdf: Path, task: str, length: float) -> tuple[float, np.ndarray]:
    """Index at q = 0 of the written URDF, from Pinocchio alone and one SVD per locked joint."""
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    J6 = pin.computeFrameJacobian(
        model, data, np.zeros(model.nq), model.getFrameId("tip"), pin.LOCAL_WORLD_ALIGNED
    )
    J6 = np.array(J6)
    J6[:3] /= length
    J = J6[task_rows(task)]
    n = J.shape[1]
    locked = [np.linalg.svd(np.delete(J, f, axis=1), compute_uv=False)[-1] for f in range(n)]
    return min(locked) / np.linalg.svd(J, compute_uv=False)[0], J


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, int], tuple]:
    """Each case synthesised (a small family, for speed) and written."""
    out = {}
    for task, n in CASES:
        if (task, n) == ("pose", 8):  # sensible 8-joint arms are rare: the command's defaults
            arm = synthesize(task, n)
        else:
            arm = synthesize(task, n, designs=1 if (task, n) == ("pose", 7) else 4, orders=2)
        folder = tmp_path_factory.mktemp(f"{task}_{n}") / "arm"
        paths = write_arm(arm, folder, command="test")
        out[(task, n)] = (arm, paths)
    return out


@pytest.mark.slow
@pytest.mark.parametrize(("task", "n"), CASES)
def test_written_urdf_is_optimal_under_pinocchio_alone(written: dict, task: str, n: int) -> None:
    arm, paths = written[(task, n)]
    index, J = pinocchio_index(paths["urdf"], task, arm.length)
    ideal = math.sqrt((n - arm.m) / n)
    assert np.allclose(J, arm.jacobian, atol=1e-9)
    if (task, n) == ("pose", 7):
        assert not arm.attainable
        assert POSE7_BEST - 1e-4 <= index / ideal < 0.9999
        assert "no solution" in arm.evidence
    else:
        assert arm.attainable
        assert index >= 0.9999 * ideal
        assert abs(arm.efficiency - 1) < 1e-9


@pytest.mark.parametrize(("task", "n"), CASES)
def test_loads_back_through_the_toml_and_the_urdf(written: dict, task: str, n: int) -> None:
    arm, paths = written[(task, n)]
    for source in (paths["toml"], paths["urdf"]):
        back = load_arm(str(source), tip="tip")
        assert back.task.name == task and back.length == pytest.approx(arm.length)
        ft = fault_tolerance(back.jacobian(back.pose("nominal")))
        assert float(ft.efficiency) == pytest.approx(arm.efficiency, abs=1e-9)
        assert np.allclose(back.lower, -math.pi) and np.allclose(back.upper, math.pi)


def test_audit_reads_the_written_arm(written: dict, capsys: pytest.CaptureFixture[str]) -> None:
    arm, paths = written[("pose", 8)]
    payload = run_json(
        capsys, "audit", "--urdf", str(paths["urdf"]), "--tip", "tip", "--pose", "nominal", "--json"
    )
    assert payload["efficiency"] >= 0.9999
    assert payload["task"] == "pose" and payload["length"] == pytest.approx(arm.length)


@pytest.mark.parametrize(("task", "n"), CASES)
def test_chain_follows_the_lines_and_its_dh_rows(written: dict, task: str, n: int) -> None:
    arm, _ = written[(task, n)]
    chain = arm.chain
    for row, placement in zip(chain.dh, chain.placements, strict=True):
        assert np.allclose(dh_transform(row), placement, atol=1e-12)
    assert chain.dh_residual < 1e-9
    assert chain.reach == pytest.approx(arm.reach) and arm.reach == pytest.approx(1.0)
    # the nominal Jacobian is that of the axes, and the axes are lines of the chain's frames
    lines = arm.lines
    J = task_jacobian(lines, task).copy()
    J[[i for i, r in enumerate(task_rows(task)) if r < 3]] /= arm.length
    assert np.allclose(J, arm.jacobian, atol=1e-12)


def test_chain_jacobians_match_pinocchio_away_from_the_nominal_pose(
    written: dict, rng: np.random.Generator
) -> None:
    arm, paths = written[("pose", 8)]
    model = pin.buildModelFromUrdf(str(paths["urdf"]))
    data = model.createData()
    Q = rng.uniform(-math.pi, math.pi, size=(5, arm.n))
    ours = arm.chain.spatial_jacobians(Q)
    for q, J in zip(Q, ours, strict=True):
        ref = pin.computeFrameJacobian(
            model, data, q, model.getFrameId("tip"), pin.LOCAL_WORLD_ALIGNED
        )
        assert np.allclose(J, ref, atol=1e-12)


@pytest.mark.parametrize(("task", "n"), CASES)
def test_links_are_sensible(written: dict, task: str, n: int) -> None:
    arm, _ = written[(task, n)]
    assert arm.violations == ()
    segments = arm.chain.segments()
    nonzero = segments[segments > ZERO_LENGTH * arm.reach]  # the library's zero (1 um per m)
    assert np.all(nonzero >= arm.min_link - 1e-12)
    assert arm.chain.coincident_pairs() == []
    assert 0 < arm.neighbourhood_radius <= 2.0
    assert arm.workspace_median > 0


def test_pose_axes_sit_at_distance_L_and_sigma_squared_is_n_over_3(written: dict) -> None:
    arm, _ = written[("pose", 8)]
    assert np.allclose(arm.lines.distances(), arm.length, rtol=1e-9)
    assert np.allclose(arm.measures.sigma**2, 8 / 3, rtol=1e-9)


def test_planar_pose_design_has_a_sign_vector_in_its_row_space(written: dict) -> None:
    arm, _ = written[("planar-pose", 4)]
    _, _, Vt = np.linalg.svd(arm.jacobian)
    s = sign_vector(Vt, 3)
    assert s is not None
    # rotating the task frame so that the angular row is s / sqrt(n): all entries equal up to sign
    assert np.allclose(np.abs(arm.jacobian[2]), np.abs(arm.jacobian[2, 0]))


def test_sign_condition_on_the_papers_design_and_a_random_one() -> None:
    vt = eq23_vt()
    s = sign_vector(vt, 3)
    assert s is not None and np.allclose(vt[3:] @ s, 0)
    assert sorted(s) == [-1, -1, 1, 1]
    # for n = 4 the null vector of every optimal design is (+-1/2, ...): always realisable
    assert sign_vector(givens_design(3, 4, seed=3).vt, 3) is not None
    # a Haar-random (3, 5) Givens design has no sign vector in its row space
    assert all(sign_vector(givens_design(3, 5, seed=s).vt, 3) is None for s in range(5))


def test_the_sqrt3_sqrt3_1_arm_of_eq16_is_in_the_planar_family() -> None:
    J = eq16_vt()[:2] * math.sqrt(3 / 2)  # unit columns, 120 degrees apart
    lengths = {}
    for signs in ((1.0, 1.0, 1.0), (1.0, -1.0, 1.0)):
        lines = planar_lines(J, np.array(signs))
        chain = chain_from_lines(lines)
        seg = chain.segments()[chain.segments() > 1e-12]
        lengths[signs] = seg / seg.min()
        assert float(fault_tolerance(task_jacobian(lines, "planar")).efficiency) == pytest.approx(1)
    assert np.allclose(lengths[(1.0, 1.0, 1.0)], [math.sqrt(3), math.sqrt(3), 1])
    assert np.allclose(lengths[(1.0, -1.0, 1.0)], [1, 1, 1])


def test_registry_isotropic_arm_is_the_eq16_arm() -> None:
    # robots/planar_3r_isotropic has links sqrt(3) r, sqrt(3) r, r: optimal at its pose
    arm = load_arm("planar_3r_isotropic")
    assert float(fault_tolerance(arm.jacobian(arm.pose("isotropic"))).efficiency) == pytest.approx(
        1
    )


def test_designs_are_givens_fixed_points() -> None:
    for task, n in (("planar-pose", 5), ("pose", 9)):
        design = make_design(DesignTask(task, n, 1, 0, 0, reference_index(task, n, 1)))
        J = task_jacobian(design.variants[0], task)
        _, _, Vt = np.linalg.svd(J)
        assert givens_design(J.shape[0], n, start=Vt, tol=1e-10).rotations == 0


@pytest.mark.slow
def test_exact_solver_meets_the_optimality_equations(rng: np.random.Generator) -> None:
    for task, n in (("planar-pose", 4), ("pose", 8), ("pose", 9)):
        param = Parametrisation(task, n)
        sigma2 = forced_sigma2(task, n)
        assert sigma2 is not None
        solved = 0
        for _ in range(5):  # most seeded starts reach a solution; each one reached is exact
            x, residual = solve_optimal(param, param.random(rng), sigma2)
            if residual >= 1e-10:
                continue
            solved += 1
            J = param.jacobian(x)
            assert np.allclose(J @ J.T, sigma2 * np.eye(J.shape[0]), atol=1e-9)
            assert float(fault_tolerance(J).efficiency) == pytest.approx(1, abs=1e-9)
        assert solved >= 3


def test_parametrisation_gradient_against_finite_differences(rng: np.random.Generator) -> None:
    for task in ("planar-pose", "pose"):
        param = Parametrisation(task, 5)
        x = param.random(rng)
        G = rng.standard_normal(param.jacobian(x).shape)
        grad = param.pullback(x, G)
        h = 1e-6
        for k in range(param.size):
            e = np.zeros_like(x)
            e[k] = h
            num = np.sum(G * (param.jacobian(x + e) - param.jacobian(x - e))) / (2 * h)
            assert grad[k] == pytest.approx(num, abs=1e-6)


def test_pose_lines_realise_the_parametrised_columns(rng: np.random.Generator) -> None:
    for task in ("planar-pose", "pose"):
        param = Parametrisation(task, 6)
        x = param.random(rng)
        assert np.allclose(task_jacobian(param.lines(x), task), param.jacobian(x), atol=1e-12)


def test_evaluation_is_pure_and_the_executor_is_pluggable() -> None:
    task = DesignTask("position", 4, 1, 7, 3, reference_index("position", 4, 1), orders=1)
    a, b = evaluate_design(task), evaluate_design(task)
    assert [c.order for c in a] == [c.order for c in b]
    assert [c.radius for c in a] == [c.radius for c in b]
    from ftarm.executor import EmbeddedExecutor

    seen = []

    class Backwards(EmbeddedExecutor):
        """Runs the chunks last first, merging them in order: the answer must not change."""

        def run(self, func, shared, tasks, merge, *, describe=str, progress=None):
            results = {i: func(shared, t) for i, t in reversed(list(enumerate(tasks)))}
            seen.extend(tasks)
            for i in range(len(tasks)):
                merge(i, results[i])

    arm = synthesize("position", 4, seed=7, designs=3, orders=1, executor=Backwards())
    assert [t.index for t in seen] == [0, 1, 2]
    again = synthesize("position", 4, seed=7, designs=3, orders=1)
    assert np.allclose(arm.chain.placements, again.chain.placements)


@pytest.mark.cluster
@pytest.mark.slow
def test_the_family_search_on_a_local_two_worker_cluster_is_the_embedded_one() -> None:
    """The candidate designs evaluated by two Dask worker processes: the same arm, bit for bit."""
    from ftarm.executor import DaskExecutor

    embedded = synthesize("position", 4, seed=7, designs=3, orders=1)
    with DaskExecutor.local(2) as cluster:
        remote = synthesize("position", 4, seed=7, designs=3, orders=1, executor=cluster)
        stats = cluster.last_run
        assert stats is not None and set(stats.by_worker) <= set(cluster.worker_addresses())
    np.testing.assert_array_equal(remote.chain.placements, embedded.chain.placements)
    assert remote.efficiency == embedded.efficiency
    assert remote.summary() == embedded.summary()


def test_reach_scales_the_arm_and_length_sets_the_pose_scale() -> None:
    small = synthesize("planar", 4, designs=1, orders=1)
    big = synthesize("planar", 4, designs=1, orders=1, reach=2.5)
    assert big.reach == pytest.approx(2.5)
    assert big.length == pytest.approx(2.5 * small.length)
    assert big.efficiency == pytest.approx(1)
    unit = synthesize("planar", 4, designs=1, orders=1, length=0.1)
    assert unit.reach == pytest.approx(1) and unit.length == 0.1
    assert unit.efficiency == pytest.approx(1)
    sized = synthesize("planar-pose", 4, designs=1, orders=1, length=0.2)
    assert sized.length == pytest.approx(0.2)
    assert np.allclose(sized.lines.distances(), math.sqrt(2) * 0.2)


def test_min_link_is_respected() -> None:
    arm = synthesize("position", 4, designs=2, orders=2, min_link=0.15)
    assert arm.min_link == pytest.approx(0.15)
    seg = arm.chain.segments()
    if not arm.violations:
        assert np.all((seg <= ZERO_LENGTH * arm.reach) | (seg >= 0.15 - 1e-12))


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--task", "planar", "--joints", "2"], "needs more than 2 joints"),
        (["--task", "pose", "--joints", "6"], "needs more than 6 joints"),
        (["--task", "orientation", "--joints", "5"], "synthesises arms for the tasks"),
        (["--task", "planer", "--joints", "5"], "did you mean 'planar'"),
        (["--task", "planar", "--joints", "3", "--reach", "0"], "positive number"),
        (["--task", "planar", "--joints", "3", "--reach", "-1"], "positive number"),
        (["--task", "planar", "--joints", "3", "--failures", "3"], "failures must be 1 or 2"),
        (
            ["--task", "pose", "--joints", "8", "--reach", "1", "--length", "0.1"],
            "not both",
        ),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], words: str
) -> None:
    out = tmp_path / "arm"
    status, stdout, err = run(capsys, "synthesize", *argv, "--out", str(out))
    assert status == 2
    assert_one_line_error(err)
    assert words in err
    assert not out.exists()


def test_existing_folder_needs_force(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "arm"
    out.mkdir()
    status, _, err = run(
        capsys, "synthesize", "--task", "planar", "--joints", "3", "--out", str(out)
    )
    assert status == 2
    assert_one_line_error(err)
    assert "--force" in err
    assert list(out.iterdir()) == []
    payload = run_json(
        capsys,
        "synthesize",
        "--task",
        "planar",
        "--joints",
        "3",
        "--designs",
        "1",
        "--out",
        str(out),
        "--force",
        "--json",
    )
    assert sorted(p.name for p in out.iterdir()) == ["arm.srdf", "arm.toml", "arm.urdf"]
    assert payload["reloaded_efficiency"] == pytest.approx(1)
    for key in (
        "dh",
        "convention",
        "length",
        "reach",
        "attainable",
        "efficiency",
        "neighbourhood_radius",
        "workspace_median",
        "files",
        "nominal",
        "worst_case",
    ):
        assert key in payload
    assert len(payload["dh"]) == 3 and payload["attainable"] is True


def test_text_output_names_the_convention_and_the_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "arm"
    status, stdout, err = run(
        capsys,
        "synthesize",
        "--task",
        "position",
        "--joints",
        "4",
        "--designs",
        "1",
        "--out",
        str(out),
        "--reach",
        "0.8",
    )
    assert status == 0, err
    assert "Modified DH" in stdout and "efficiency 1.000000" in stdout
    assert "arm.toml --pose nominal" in stdout
    toml = (out / "arm.toml").read_text()
    assert "nominal = [0.0, 0.0, 0.0, 0.0]" in toml and "[[synthesis.dh]]" in toml
    assert "--reach 0.8" in toml


@pytest.mark.slow
@pytest.mark.parametrize(("task", "n"), [("planar", 4), ("position", 5), ("planar-pose", 5)])
def test_two_failure_synthesis_realises_the_best_two_failure_design(
    tmp_path: Path, task: str, n: int
) -> None:
    from itertools import combinations

    from ftarm.designs.two_failures import two_failure_design

    arm = synthesize(task, n, failures=2, designs=1, orders=1)
    paths = write_arm(arm, tmp_path / "arm", command="test")
    _, J = pinocchio_index(paths["urdf"], task, arm.length)
    s1 = np.linalg.svd(J, compute_uv=False)[0]
    pairs = min(
        np.linalg.svd(np.delete(J, list(p), axis=1), compute_uv=False)[arm.m - 1]
        for p in combinations(range(n), 2)
    )
    target = two_failure_design(arm.m, n).value
    assert arm.reference == pytest.approx(target)
    assert pairs / s1 >= 0.9999 * target
    assert arm.attainable and arm.failures == 2
    assert pairs / s1 > two_failure_design(arm.m, n).givens_value


def test_pose_equations_have_no_solution_for_7_joints_and_many_for_8() -> None:
    from ftarm.synthesis.realisability import pose_equations, pose_equations_minimum

    rng = np.random.default_rng(0)
    for _ in range(3):
        residual, frames = pose_equations_minimum(7, rng)
        assert residual == pytest.approx(0.238383, abs=1e-5)  # docs/theory.md, 5.4
        assert np.linalg.norm(pose_equations(frames)) == pytest.approx(residual)
    residual, frames = pose_equations_minimum(8, rng)
    assert residual < 1e-10
    v, z = frames[:, :, 0], frames[:, :, 2]
    J = np.vstack([v.T, z.T])  # columns (v, z) of unit axes at distance L
    assert float(fault_tolerance(J).efficiency) == pytest.approx(1, abs=1e-9)


def test_batch_measures_agree_with_fault_tolerance(rng: np.random.Generator) -> None:
    from ftarm.synthesis.builder import batch_measures

    for m, n, k in ((2, 3, 1), (3, 5, 1), (6, 8, 1), (3, 5, 2), (6, 8, 2)):
        J = rng.standard_normal((40, m, n)) * rng.uniform(0.1, 2.0, size=(40, 1, n))
        ours, ref = batch_measures(J, k), fault_tolerance(J, k)
        assert np.allclose(ours.worst_case, ref.worst_case, atol=1e-9)
        assert np.allclose(ours.index, ref.index, atol=1e-9)


@pytest.mark.slow
def test_segment_distances_against_sampling(rng: np.random.Generator) -> None:
    from ftarm.synthesis.shape import segment_distances

    P0, P1, Q0, Q1 = (rng.normal(size=(60, 3)) for _ in range(4))
    Q1[:10] = Q0[:10]  # points
    P1[10:15] = P0[10:15]
    P1[15:20] = P0[15:20] + (Q1[15:20] - Q0[15:20])  # parallel
    t = np.linspace(0, 1, 801)
    sampled = np.array(
        [
            np.min(
                np.linalg.norm(
                    (P0[k] + t[:, None] * (P1[k] - P0[k]))[:, None]
                    - (Q0[k] + t[:, None] * (Q1[k] - Q0[k]))[None],
                    axis=2,
                )
            )
            for k in range(60)
        ]
    )
    ours = segment_distances(P0, P1, Q0, Q1)
    assert np.all(ours <= sampled + 1e-12)
    assert np.all(sampled - ours < 1e-2 * np.maximum(1.0, sampled))


@pytest.mark.parametrize(("task", "n"), CASES)
def test_bodies_do_not_overlap_at_the_nominal_pose(written: dict, task: str, n: int) -> None:
    from ftarm.synthesis.shape import self_clearance

    arm, paths = written[(task, n)]
    gap, _ = self_clearance(arm.chain, arm.scale)
    assert gap == pytest.approx(arm.clearance)
    assert gap >= 0.01 - 1e-12  # the pose search's default clearance (10 mm)
    # the written collision geometry is those bodies: Pinocchio finds as many cylinders
    model = pin.buildModelFromUrdf(str(paths["urdf"]))
    geom = pin.buildGeomFromUrdf(model, str(paths["urdf"]), pin.GeometryType.COLLISION)
    from ftarm.synthesis.shape import pieces

    assert geom.ngeoms == len(pieces(arm.chain, arm.scale))


def test_show_draws_a_written_arm(
    written: dict, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, paths = written[("pose", 7)]
    page = tmp_path / "arm7.html"
    status, out, err = run(
        capsys,
        "show",
        str(paths["urdf"]),
        "--lock",
        "joint4",
        "--scale",
        "0.4",
        "--html",
        str(page),
    )
    assert status == 0, err
    assert "pose 'ready'" in out or "pose 'nominal'" in out
    assert page.stat().st_size > 10_000


@pytest.mark.slow
def test_compare_beside_a_synthesised_arm(capsys: pytest.CaptureFixture[str]) -> None:
    payload = run_json(capsys, "compare", "planar_4r", "--synthesize", "--json")
    peer = payload["synthesized"]
    assert peer["task"] == "planar" and peer["n"] == 4 and peer["attainable"] is True
    assert peer["efficiency"] == pytest.approx(1.0, abs=1e-9)
    assert payload["efficiency"] < peer["efficiency"]
    assert "ftarm synthesize --task planar --joints 4" in peer["command"]
    status, out, err = run(capsys, "compare", "planar_4r", "--synthesize")
    assert status == 0 and "synthesised 4-joint arm for the planar task" in out


def test_compare_synthesize_refuses_other_tasks_first(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(capsys, "compare", "panda", "--task", "orientation", "--synthesize")
    assert status == 2 and out == ""
    assert_one_line_error(err)
    assert "synthesised for the tasks" in err


def test_the_written_toml_brings_its_srdf_and_empty_cell(written: dict) -> None:
    from ftarm.cell.collision import arm_collision_model

    _, paths = written[("position", 4)]
    model = arm_collision_model(load_arm(str(paths["toml"])))
    assert model.srdf == paths["srdf"].resolve() and model.pair_source == "srdf"
    assert model.cell.source == "arm.toml [cell]" and model.cell.obstacles == ()


def test_headers_list_the_link_rules_an_arm_breaks(written: dict) -> None:
    """A header that says 'attainable: true' also says which link rules the arm breaks."""
    import dataclasses
    import sys
    import xml.etree.ElementTree as ET

    from ftarm.synthesis.writer import toml_text, urdf_text

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib

    arm, _ = written[("planar", 4)]
    assert "every link rule met" in toml_text(arm, "cmd").splitlines()[1]
    broken = ("link4 and link9 overlap by 7.8 mm", "piece 3 is 2 mm -- under the 5 mm minimum")
    bad = dataclasses.replace(arm, violations=broken)
    head = toml_text(bad, "cmd").splitlines()[1]
    assert "attainable: true" in head and "2 link rule(s) NOT met" in head
    assert all(v in head for v in broken)
    tomllib.loads(toml_text(bad, "cmd"))  # still TOML
    urdf = urdf_text(bad)
    assert "NOT met: link4 and link9 overlap by 7.8 mm" in urdf
    ET.fromstring(urdf.encode("utf-8"))  # still XML ("--" is not in the comment)
