"""The workspace map: cells, binning, the tip-in-cube refinement, outputs and bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from cli_helpers import assert_one_line_error, run, run_json

from ftarm.arm.arm import load_arm
from ftarm.cell.constraints import UNCONSTRAINED
from ftarm.exceptions import TooManyCellsError
from ftarm.workmap import KEEP, CellSamples, Grid, fault_tolerance_map
from ftarm.workmap.binning import _Best, _top

#: The issue's done-when command.
DONE_WHEN = (
    "map",
    "panda",
    "--task",
    "position",
    "--region",
    "0.3:0.6,-0.15:0.15,0.2:0.5",
    "--cell-size",
    "0.05",
    "--no-collisions",
    "--limit-margin",
    "0",
)


def test_grid_tiles_from_the_lower_corner() -> None:
    g = Grid.over([(0.0, 0.3), (-0.1, 0.1), (0.2, 0.31)], 0.1)
    assert g.shape == (3, 2, 2)  # 0.11 m of z needs two cells, the last reaching past 0.31
    assert g.count == 12
    centres = g.centres()
    assert np.allclose(centres[0], [0.05, -0.05, 0.25])
    cells = g.locate(centres)
    assert np.array_equal(cells, np.arange(12))
    assert np.array_equal(g.locate(np.array([[0.35, 0.0, 0.25], [-0.01, 0, 0.25]])), [-1, -1])
    for flat in range(g.count):
        for other in g.neighbours(flat):
            assert np.sum(np.abs(g.ijk(other) - g.ijk(flat))) == 1
            assert flat in g.neighbours(other)
    assert len(g.neighbours(0)) == 3


def test_top_keeps_the_best_of_each_cell_in_order(rng: np.random.Generator) -> None:
    cells = rng.integers(0, 5, 200)
    scores = rng.normal(size=200)
    keep = _top(cells, scores, KEEP)
    for c in range(5):
        mine = np.sort(scores[cells == c])[::-1][:KEEP]
        assert np.array_equal(scores[keep][cells[keep] == c], mine)


def test_merging_chunks_keeps_the_overall_best(rng: np.random.Generator) -> None:
    best = _Best(4, 2)
    everything: dict[int, list[float]] = {c: [] for c in range(4)}
    for _ in range(5):
        cells = np.array([0, 2, 3])
        scores = np.sort(rng.normal(size=(3, KEEP)), axis=1)[:, ::-1]
        best.merge(CellSamples(cells, scores, rng.normal(size=(3, KEEP, 2))))
        for c, s in zip(cells, scores, strict=True):
            everything[int(c)] += s.tolist()
    for c in (0, 2, 3):
        assert np.allclose(best.scores[c], sorted(everything[c], reverse=True)[:KEEP])
    assert np.all(np.isneginf(best.scores[1]))


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_compiled_tip_poses_match_pinocchio(name: str) -> None:
    from ftarm._kernels.tips import chain_tip_poses

    arm = load_arm(name)
    Q = arm.sample(64, seed=3)
    P, R = chain_tip_poses(Q, *arm._chain)
    for q, p, r in zip(Q, P, R, strict=True):
        rot, pos = arm.tip_pose(q)
        assert np.allclose(p, pos, atol=1e-12)
        assert np.allclose(r, rot, atol=1e-12)


@pytest.fixture(scope="module")
def done_when(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, list[dict], Path]:
    """The issue's command, run once: its JSON and the CSV's rows."""
    from ftarm.cli import main

    out = tmp_path_factory.mktemp("map")
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(io.StringIO()):
        status = main([*DONE_WHEN, "--out", str(out), "--json"])
    assert status == 0
    payload = json.loads(buffer.getvalue())
    with (out / "panda_map.csv").open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    return payload, rows, out


@pytest.mark.slow
def test_done_when_every_pose_puts_the_tcp_in_its_cube(done_when: tuple) -> None:
    payload, rows, out = done_when
    arm = load_arm("panda", task="position")
    assert payload["cells"] == len(rows) == 216
    assert (out / "panda_map.png").stat().st_size > 10_000
    assert payload["reachable_cells"] == sum(r["reachable"] == "1" for r in rows) > 200
    size = payload["cell_size"]
    for row in rows:
        if row["reachable"] != "1":
            continue
        centre = np.array([float(row[a]) for a in "xyz"])
        q = np.array([float(row[j]) for j in arm.joint_names])
        arm.check_q(q)
        _, tip = arm.tip_pose(q)
        assert np.all(np.abs(tip - centre) <= size / 2), (centre, tip)


def test_done_when_values_recompute_from_scratch(done_when: tuple) -> None:
    """A fresh Pinocchio model and one SVD per locked joint give the CSV's values."""
    payload, rows, _ = done_when
    from ftarm.arm.registry import get_spec

    spec = get_spec("panda")
    model = pin.buildModelFromUrdf(str(spec.urdf))
    data = model.createData()
    names = [f"panda_joint{i}" for i in range(1, 8)]
    frame = model.getFrameId("panda_hand_tcp")
    best = -1.0
    for row in rows:
        if row["reachable"] != "1":
            continue
        q = pin.neutral(model)
        for name in names:
            q[model.joints[model.getJointId(name)].idx_q] = float(row[name])
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        cols = [model.joints[model.getJointId(name)].idx_v for name in names]
        Jt = J[:3, cols] / 0.5  # the position task in units of L = 0.5 m
        locked = [np.linalg.svd(np.delete(Jt, f, 1), compute_uv=False)[-1] for f in range(7)]
        assert abs(min(locked) - float(row["worst_case"])) < 1e-9
        # the critical joint is a minimiser (at a max-min optimum several joints tie)
        assert locked[names.index(row["critical_joint"])] <= min(locked) + 1e-9
        sigma = np.linalg.svd(Jt, compute_uv=False)
        assert abs(min(locked) / sigma[0] - float(row["index"])) < 1e-9
        best = max(best, min(locked))
    assert payload["best"]["value"] == pytest.approx(best, abs=1e-12)


def test_done_when_json_summary(done_when: tuple) -> None:
    payload, rows, _ = done_when
    values = sorted(float(r["value"]) for r in rows if r["reachable"] == "1")
    assert payload["value"]["p50"] == pytest.approx(float(np.median(values)))
    assert payload["above_threshold"] == pytest.approx(np.mean(np.array(values) > 0.1))
    assert payload["best"]["value"] == values[-1]
    assert payload["ideal"] == pytest.approx(np.sqrt(4 / 7))
    assert payload["empty"] is False
    assert payload["constraints"]["collisions"] is False
    documented = {"robot", "tip", "task", "task_rows", "length", "joint_names", "m", "n"}
    documented |= {"objective", "failures", "orientation", "orientation_tolerance", "region"}
    documented |= {"cell_size", "shape", "cells", "reachable_cells", "reachable_share"}
    documented |= {"converged_cells", "empty", "threshold", "above_threshold", "ideal", "best"}
    documented |= {"value", "worst_case", "index", "samples", "seed", "seconds", "constraints"}
    documented |= {"structurally_intolerant", "structural_explanation", "unit"}
    documented |= {"nearly_intolerant", "near_structural_warning", "unreached"}
    assert payload["unit"] == "unitless"
    assert set(payload) == documented | {"csv", "figure", "identity"}  # docs/cli.md, map --json
    assert payload["structurally_intolerant"] == [] and payload["structural_explanation"] is None


def test_a_held_orientation_stays_within_its_tolerance() -> None:
    arm = load_arm("panda", task="position")
    result = fault_tolerance_map(
        arm,
        region=[(0.4, 0.5), (-0.05, 0.05), (0.3, 0.35)],
        cell_size=0.05,
        orientation=(np.pi, 0.0, 0.0),
        tolerance=0.2,
        constraints=UNCONSTRAINED,
        samples=1 << 16,
    )
    held = pin.rpy.rpyToMatrix(np.pi, 0.0, 0.0)
    assert result.reachable_count >= 1
    for cell in np.flatnonzero(result.reachable):
        R, p = arm.tip_pose(result.q[cell])
        assert np.linalg.norm(pin.log3(held.T @ R)) <= 0.2 + 1e-9
        lo = result.grid.lower(cell)
        assert np.all(p >= lo) and np.all(p <= lo + 0.05)
    d = result.to_dict()
    assert d["orientation"] == [np.pi, 0.0, 0.0]
    assert d["orientation_tolerance"] == 0.2


@pytest.mark.slow
@pytest.mark.parametrize(("objective", "unit"), [("slowed:0.5", "m/s"), ("free-swinging", "")])
def test_a_map_ranks_by_the_failure_modes(objective: str, unit: str) -> None:
    """Each reachable cell's value is the objective at its pose, in the objective's unit."""
    from ftarm import fault_tolerance
    from ftarm.search.objectives import get_objective

    arm = load_arm("planar_3r")
    result = fault_tolerance_map(
        arm,
        region=[(0.2, 0.8), (-0.3, 0.3), (-0.1, 0.1)],
        cell_size=0.3,
        objective=objective,
        constraints=UNCONSTRAINED,
        samples=4096,
        polish_cells=2,
    )
    chosen = get_objective(objective, arm=arm)
    assert result.unit == (unit or "unitless") and result.to_dict()["unit"] == result.unit
    cells = np.flatnonzero(result.reachable)
    assert cells.size > 0
    for cell in cells:
        q = result.q[cell]
        J = arm.jacobian(q)
        ft = fault_tolerance(J)
        value = float(np.min(chosen.values_at(q, J, ft)))
        assert result.value[cell] == pytest.approx(value, rel=1e-9, abs=1e-12)
        assert result.worst_case[cell] == pytest.approx(float(ft.worst_case), abs=1e-9)


def test_too_many_cells_names_the_cap() -> None:
    arm = load_arm("panda", task="position")
    with pytest.raises(TooManyCellsError, match="raise max_cells"):
        fault_tolerance_map(arm, region=[(0, 1), (0, 1), (0, 1)], cell_size=0.01, max_cells=1000)


def test_an_unreachable_region_is_an_empty_map() -> None:
    arm = load_arm("panda", task="position")
    result = fault_tolerance_map(
        arm, region=[(3, 3.1), (3, 3.1), (3, 3.1)], constraints=UNCONSTRAINED, samples=4096
    )
    assert result.empty and result.best_cell is None
    assert result.to_dict()["best"] is None


def test_the_map_reports_the_structural_finding() -> None:
    """The S-R-S elbow: the map's summary names it, whatever cells are reached."""
    arm = load_arm("srs_7r", task="pose")
    result = fault_tolerance_map(
        arm, region=[(3, 3.1), (3, 3.1), (3, 3.1)], constraints=UNCONSTRAINED, samples=256
    )
    d = result.to_dict()
    assert d["structurally_intolerant"] == ["joint4"]
    assert d["structural_explanation"].startswith("locking joint4 leaves the pose task")
    panda = load_arm("panda", task="position")
    d = fault_tolerance_map(
        panda, region=[(3, 3.1), (3, 3.1), (3, 3.1)], constraints=UNCONSTRAINED, samples=256
    ).to_dict()
    assert d["structurally_intolerant"] == [] and d["structural_explanation"] is None


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("--region", "0.6:0.3,-0.1:0.1,0.2:0.5"), "x range 0.6:0.3 is empty"),
        (("--region", "0.3:0.6,0.1:-0.1,0.2:0.5"), "y range"),
        (("--region", "0.3:0.6,0.1"), "--region must be x0:x1,y0:y1,z0:z1"),
        (("--region", "0.3:0.6"), "--region must be x0:x1,y0:y1,z0:z1"),
        (("--region", "0.3:0.6,a:b,0:1"), "--region's y range must be LO:HI"),
        (("--cell-size", "0"), "cell size must be a positive"),
        (("--cell-size", "-0.05"), "cell size must be a positive"),
        (("--region", "-1:1,-1:1,0:1", "--cell-size", "0.005"), "over the cap of 250000"),
        (("--orientation", "1,2"), "three numbers roll,pitch,yaw"),
        (("--orientation", "a,b,c"), "three numbers roll,pitch,yaw"),
        (("--region", "3:3.1,3:3.1,3:3.1", "--samples", "4096"), "the map is empty"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, args: tuple[str, ...], words: str
) -> None:
    out = tmp_path / "out"
    status, stdout, err = run(
        capsys, "map", "panda", "--task", "position", "--no-collisions", *args, "--out", str(out)
    )
    assert status == 2, err
    assert_one_line_error(err.splitlines()[-1])
    assert words in err
    assert not out.exists() or not any(out.iterdir())


def test_show_draws_the_map_around_the_arm_at_the_best_cell(
    capsys: pytest.CaptureFixture[str], done_when: tuple, tmp_path: Path
) -> None:
    from ftarm import viewer

    payload, rows, out = done_when
    page = tmp_path / "map.html"
    status, stdout, err = run(
        capsys,
        "show",
        "panda",
        "--task",
        "position",
        "--map",
        str(out / "panda_map.csv"),
        "--html",
        str(page),
    )
    assert status == 0, err
    best = payload["best"]
    assert f"locked: {best['critical_joint']}" in stdout
    assert "the best cell of the map" in stdout
    assert f"{payload['reachable_cells']} reachable cells of 0.05 m, the best " in stdout
    commands = viewer.decode_page_commands(page.read_text(encoding="utf-8"))
    drawn = {c["path"] for c in commands if c["type"] == "set_object"}
    assert "/meshcat/ftarm/map/solid" in drawn  # the best tenth solid, the others points
    (outline,) = [c for c in commands if c["type"] == "set_transform" and "/map/best" in c["path"]]
    assert np.allclose(np.array(outline["matrix"]).reshape(4, 4).T[:3, 3], best["centre"])


def test_show_refuses_a_map_of_other_joints(
    capsys: pytest.CaptureFixture[str], done_when: tuple, tmp_path: Path
) -> None:
    _, _, out = done_when
    status, _, err = run(
        capsys,
        "show",
        "ur5",
        "--map",
        str(out / "panda_map.csv"),
        "--html",
        str(tmp_path / "x.html"),
    )
    assert status == 2
    assert_one_line_error(err)
    assert "is for other joints" in err
    assert not (tmp_path / "x.html").exists()


@pytest.mark.slow
def test_unreached_cubes_are_search_verdicts_with_the_effort(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """The cubes no usable pose was found in are a sampler's verdict, said so in the text, the
    JSON and the CSV (the map used to print only 'reachable: 1 cells (50.0 %)')."""
    args = ("map", "planar_3r", "--region", "0.6:1.4,-0.2:0.2,-0.1:0.1", "--cube-size", "0.2")
    args += ("--samples", "2000", "--no-collisions", "--polish", "2", "--out", str(tmp_path))
    status, out, err = run(capsys, *args)
    assert status == 0, err
    assert "reachable: 4 cubes (50.0 %)" in out
    assert "not reached: 4 cubes, a search verdict (no usable pose among 2000 samples" in out
    assert "may still be reachable" in out
    with (tmp_path / "planar_3r_map.csv").open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert {(r["reachable"], r["verdict"]) for r in rows} == {("1", "reached"), ("0", "search")}
    payload = run_json(capsys, *args, "--force", "--json")
    assert payload["unreached"] == {"cells": 4, "verdict": "search", "samples": 2000}


def test_show_refuses_a_map_replayed_without_its_tool_task_or_length(
    capsys: pytest.CaptureFixture[str], done_when: tuple, tmp_path: Path
) -> None:
    """The map keeps the arm's identity beside its CSV; show refuses an arm loaded otherwise
    (rtb-data's IRB140 printed 0.1610 for a map cell of 0.4583 made with a 0.15 m tool)."""
    _, _, out = done_when
    identity = json.loads((out / "panda_map.json").read_text(encoding="utf-8"))
    assert (identity["tip"], identity["tool"], identity["task"]) == (
        "panda_hand_tcp",
        None,
        "position",
    )
    for extra, words in (
        (("--task", "position", "--tool", "0,0,0.1"), "tool none (here 0,0,0.1)"),
        ((), "task position (here pose)"),
        (("--task", "position", "--length", "0.7"), "length 0.5 m (here 0.7 m)"),
    ):
        page = tmp_path / "x.html"
        status, _, err = run(
            capsys,
            "show",
            "panda",
            *extra,
            "--map",
            str(out / "panda_map.csv"),
            "--html",
            str(page),
        )
        assert status == 2, err
        assert_one_line_error(err)
        assert (
            words in err
            and "load the arm as the map did (--tip panda_hand_tcp --task position --length 0.5)"
            in err
        )
        assert not page.exists()
    lone = tmp_path / "lone.csv"  # a map without its identity: accepted, with a note
    lone.write_bytes((out / "panda_map.csv").read_bytes())
    status, _, err = run(
        capsys,
        "show",
        "panda",
        "--task",
        "position",
        "--map",
        str(lone),
        "--html",
        str(tmp_path / "y.html"),
    )
    assert status == 0, err
    assert "has no identity file" in err and "cannot be checked" in err
    status, _, err = run(  # and without its tool, the best pose puts the tip outside its cube
        capsys, "show", "panda", "--task", "position", "--tool", "0,0,0.2", "--map", str(lone),
        "--html", str(tmp_path / "z.html"),
    )  # fmt: skip
    assert status == 2 and "outside its cube" in err, err


@pytest.mark.cluster
@pytest.mark.slow
def test_the_map_on_a_local_two_worker_cluster_is_the_embedded_one() -> None:
    """The same chunks of poses and of cells, run by two Dask worker processes: the same map,
    bit for bit."""
    pytest.importorskip("distributed")
    from ftarm.executor import DaskExecutor

    arm = load_arm("panda", task="position")
    kwargs = dict(
        region=[(0.3, 0.45), (-0.05, 0.05), (0.3, 0.4)],
        cell_size=0.05,
        constraints=UNCONSTRAINED,
        samples=3 * (1 << 16) + 123,  # several sampling chunks, the last one partial
    )
    embedded = fault_tolerance_map(arm, **kwargs)
    with DaskExecutor.local(2) as cluster:
        remote = fault_tolerance_map(arm, executor=cluster, **kwargs)
        stats = cluster.last_run
        assert stats is not None and set(stats.by_worker) <= set(cluster.worker_addresses())
    for name in ("reachable", "q", "value", "worst_case", "index", "critical", "converged"):
        np.testing.assert_array_equal(getattr(remote, name), getattr(embedded, name), err_msg=name)
    a, b = embedded.to_dict(), remote.to_dict()
    a.pop("seconds"), b.pop("seconds")
    assert a == b
    assert embedded.reachable_count == embedded.grid.count == 12


def test_a_map_header_without_its_value_column_is_one_error(tmp_path: Path) -> None:
    """The header names the arm's joints but stops there: an input error, not an IndexError."""
    from ftarm.exceptions import InvalidInputError
    from ftarm.workmap.result import read_map_csv

    arm = load_arm("panda", task="position")
    path = tmp_path / "short.csv"
    columns = ["x", "y", "z", "reachable", "worst_case", "index", "critical_joint"]
    path.write_text(",".join([*columns, *arm.joint_names]) + "\n", encoding="utf-8")
    with pytest.raises(InvalidInputError, match="is for other joints"):
        read_map_csv(path, arm.joint_names)


def test_one_grid_for_maps_and_reach_counts_in_python_numbers() -> None:
    """The grid a map and ``reach --region`` share: 2-D and 3-D, no integer overflow."""
    from ftarm.exceptions import TooManyCellsError
    from ftarm.workmap.grid import Grid, parse_region

    flat = Grid.over(parse_region("0.2:0.6,-0.1:0.1"), 0.1)
    assert flat.shape == (4, 2) and flat.count == 8
    assert flat.cell_measure == pytest.approx(0.01)
    assert flat.locate(flat.centres()).tolist() == list(range(8))
    assert sorted(flat.neighbours(0)) == [1, 2]
    cube = Grid.over(parse_region("0:0.3,0:0.2,0:0.1", dims=(3,)), 0.1)
    back = Grid.of_centres(cube.centres(), 0.1)
    assert back.shape == cube.shape and np.allclose(back.origin, cube.origin)
    for size in (1e-300, 5e-324):
        with pytest.raises(TooManyCellsError, match="over the cap"):
            Grid.over([(0, 1), (0, 1), (0, 1)], size)
    with pytest.raises(TooManyCellsError, match="over the cap of 10"):
        Grid.over([(0, 1), (0, 1)], 0.1, max_cells=10)
