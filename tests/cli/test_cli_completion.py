"""P(complete) in ``ftarm reach``, ``ftarm map`` and ``ftarm plan`` (``--failure-probability``):
the outputs that carry it, agreement with the closed form of the planar 3R (docs/theory.md §10),
and bad input (one line, exit 2, nothing written)."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from cli_helpers import assert_one_line_error, run, run_json

from ftarm.failure.completion import completion_probability
from ftarm.failure.tolerant_workspace import PlanarChain

CHAIN = PlanarChain((1 / 3,) * 3, (-math.pi,) * 3, (math.pi,) * 3)
P = (0.1, 0.2, 0.3)
GIVEN = [f"--failure-probability=joint{i + 1}={v}" for i, v in enumerate(P)]
FAST = ("--angles", "4", "--bisections", "1", "--starts", "8", "--no-collisions")

BAD = [
    (("--failure-probability", "joint2=1.5"), "[0, 1]"),
    (("--failure-probability", "joint2=-0.1"), "[0, 1]"),
    (("--failure-probability", "joint1=0.6", "--failure-probability", "joint2=0.6"), "sum"),
    (("--failure-probability", "joint9=0.1"), "joint9"),
    (("--failure-probability", "joint2"), "JOINT=P"),
    (("--failure-probability", "joint2=often"), "a number"),
]


def run_error(capsys, *argv: str) -> str:
    code, out, err = run(capsys, *argv)
    assert code == 2, (code, out, err)
    assert out == ""
    assert_one_line_error(err)
    return err


def targets_file(tmp_path, points) -> str:
    path = tmp_path / "t.csv"
    path.write_text("x,y\n" + "".join(f"{x},{y}\n" for x, y in points))
    return str(path)


def test_reach_writes_the_probability_to_its_csv_and_json(capsys, tmp_path) -> None:
    path = targets_file(tmp_path, [(0.3, 0.2), (0.8, 0.3), (5.0, 5.0)])
    out = tmp_path / "out"
    d = run_json(capsys, "reach", "planar_3r", "--targets", path, *FAST, *GIVEN,
                 "--out", str(out), "--json")  # fmt: skip
    values = [t["probability"] for t in d["targets"]]
    assert values[2] == 0.0 and all(0.0 < v < 1.0 for v in values[:2])
    assert d["probability"] == pytest.approx(np.mean(values))
    assert d["failure_probability"] == {"joint1": 0.1, "joint2": 0.2, "joint3": 0.3}
    assert 0 <= d["probability_search_targets"] <= 2 and d["probability_resolution"] >= 0
    with open(out / "planar_3r_reach.csv") as f:
        rows = list(csv.DictReader(f))
    assert [float(r["probability"]) for r in rows] == pytest.approx(values)
    written = json.loads((out / "planar_3r_reach.json").read_text())
    assert written["probability"] == d["probability"]
    assert [t["probability"] for t in written["targets"]] == values


def test_reach_text_names_search_verdicts(capsys, tmp_path) -> None:
    path = targets_file(tmp_path, [(0.3, 0.2)])
    code, out, err = run(capsys, "reach", "planar_3r", "--targets", path, *FAST, *GIVEN)
    assert code == 0, err
    assert "mean P(complete): " in out and "P(complete)" in out.split("target ")[-1]
    assert "count a search verdict" in out and "lower bounds" in out


def test_reach_without_a_reachable_target_in_a_chunk(capsys, tmp_path) -> None:
    """Targets off the plane of a planar arm: no start reaches any, and no line is swept (the
    sweep used to fail on a chunk with no reachable target)."""
    path = tmp_path / "t.csv"
    path.write_text("x,y,z\n0.3,0.2,0.075\n0.1,0.2,0.075\n")
    d = run_json(capsys, "reach", "planar_3r", "--task", "position", "--targets", str(path),
                 *FAST, *GIVEN, "--json")  # fmt: skip
    assert d["reachable_count"] == 0 and d["probability"] == 0.0
    assert d["probability_search_targets"] == 2  # unreachable by search: lower bounds


@pytest.mark.parametrize(("args", "match"), BAD)
def test_reach_bad_probabilities(capsys, tmp_path, args, match) -> None:
    path = targets_file(tmp_path, [(0.3, 0.2)])
    out = tmp_path / "out"
    err = run_error(capsys, "reach", "planar_3r", "--targets", path, *args, "--out", str(out))
    assert match in err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.slow
def test_map_probability_per_cube_matches_the_closed_form(capsys, tmp_path) -> None:
    """``map --failure-probability`` on the planar 3R, one layer of cubes in its plane: each
    reached cube's P(complete) (reach's sweep at its centre) against the closed form there."""
    out = tmp_path / "out"
    d = run_json(capsys, "map", "planar_3r", "--task", "position", "--no-collisions",
                 "--limit-margin", "0", "--region=-1:1,-1:1,-0.125:0.125", "--cube-size", "0.25",
                 "--polish", "0", *GIVEN, "--out", str(out), "--json")  # fmt: skip
    c = d["completion"]
    assert c["failure_probability"] == {"joint1": 0.1, "joint2": 0.2, "joint3": 0.3}
    assert c["cubes"] == d["reachable_cells"] and c["lock_ranges"] == "each joint's limits"
    with open(out / "planar_3r_map.csv") as f:
        rows = list(csv.DictReader(f))
    reached = [r for r in rows if r["reachable"] == "1"]
    assert all(r["probability"] == "" for r in rows if r["reachable"] == "0")
    got = np.array([float(r["probability"]) for r in reached])
    points = np.array([[float(r["x"]), float(r["y"])] for r in reached])
    healthy = CHAIN.box_reach(points, CHAIN.lower, CHAIN.upper)
    expected = completion_probability(healthy, CHAIN.shares(points, CHAIN.lower, CHAIN.upper), P)
    assert np.abs(got - expected).max() < 0.01
    assert c["mean"] == pytest.approx(got.mean())
    assert len(set(np.round(expected, 2))) >= 5  # cubes that tell the joints apart
    again = run_json(capsys, "reach", "planar_3r", "--task", "position", "--map",
                     str(out / "planar_3r_map.csv"), *FAST, "--json")  # fmt: skip
    assert again["count"] == len(rows)  # the column after `converged` leaves the map readable


@pytest.mark.parametrize(("args", "match"), BAD[:4])
def test_map_bad_probabilities(capsys, tmp_path, args, match) -> None:
    out = tmp_path / "out"
    err = run_error(capsys, "map", "planar_3r", "--task", "position", "--no-collisions",
                    "--region=-1:1,-1:1,-0.125:0.125", "--cube-size", "0.25", *args,
                    "--out", str(out))  # fmt: skip
    assert match in err
    assert not out.exists() or not any(out.iterdir())


PLAN = ("planar_3r", "--path", "circle", "--start", "0.3,0.5,0.5", "--failure-times", "10")


def test_time_weights_are_the_nearest_stretches() -> None:
    from ftarm.failure.completion import time_weights

    np.testing.assert_allclose(time_weights([0.0, 1.0, 2.0], 0.0, 3.0), [0.5 / 3, 1 / 3, 1.5 / 3])
    assert time_weights([0.0], 0.0, 0.0).tolist() == [1.0]


def test_plan_finish_probability(capsys, tmp_path) -> None:
    """Each motion's P(finish) against the closed form from its own failure injection: the
    nearest-time share of the path recovered per joint."""
    out = tmp_path / "out"
    p = {"joint1": 0.1, "joint2": 0.0, "joint3": 0.3}
    args = [f"--failure-probability={j}={v}" for j, v in p.items() if v > 0]
    d = run_json(capsys, "plan", *PLAN, *args, "--out", str(out), "--json")
    assert d["failure_probability"] == p
    time = np.array(d["path"]["time"])
    for key in ("planned", "minimum_norm"):
        m = d[key]
        rec = m["recovery"]
        t = np.array(rec["times"])
        edges = np.concatenate(([time[0]], (t[1:] + t[:-1]) / 2, [time[-1]]))
        w = np.diff(edges) / (time[-1] - time[0])
        shares = np.array(rec["recoverable"], dtype=float) @ w
        assert list(m["recovered_time_share"].values()) == pytest.approx(shares)
        q = np.array(list(p.values()))
        none = np.prod(1 - q)
        only = np.array([q[i] * np.prod(np.delete(1 - q, i)) for i in range(3)])
        assert m["finish_probability"] == pytest.approx(none + only @ shares)
        assert 0 < m["finish_probability"] < 1
    written = json.loads((out / "planar_3r_plan.json").read_text())
    assert written["planned"]["finish_probability"] == d["planned"]["finish_probability"]


def test_plan_certain_failure_is_the_recovered_share(capsys) -> None:
    d = run_json(capsys, "plan", *PLAN, "--failure-probability", "joint3=1", "--json")
    m = d["planned"]
    assert m["finish_probability"] == pytest.approx(m["recovered_time_share"]["joint3"])
    code, out, err = run(capsys, "plan", *PLAN, "--failure-probability", "joint3=1")
    assert code == 0 and "P(finish)" in out and "at a time uniform over the path" in out


def test_plan_without_probabilities_has_no_finish_keys(capsys) -> None:
    d = run_json(capsys, "plan", *PLAN, "--json")
    assert "failure_probability" not in d and "finish_probability" not in d["planned"]


@pytest.mark.parametrize(("args", "match"), BAD)
def test_plan_bad_probabilities(capsys, tmp_path, args, match) -> None:
    out = tmp_path / "out"
    err = run_error(capsys, "plan", *PLAN, *args, "--out", str(out))
    assert match in err
    assert not out.exists() or not any(out.iterdir())
