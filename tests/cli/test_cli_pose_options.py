"""Tests of the pose options every pose-taking command shares: --q-from and the degrees hint."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from cli_helpers import run, run_json


def test_q_from_takes_the_q_of_any_ftarm_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    q = [0.3, -0.7, 1.1]
    nested = tmp_path / "nested.json"
    nested.write_text(json.dumps({"robot": "planar_3r", "best": {"cube": [1, 2], "q": q}}))
    top = tmp_path / "top.json"
    top.write_text(json.dumps({"q": q, "other": {"q": [9, 9, 9]}}))
    direct = run_json(capsys, "audit", "planar_3r", "--q", "0.3,-0.7,1.1", "--json")
    for path in (nested, top):
        via = run_json(capsys, "audit", "planar_3r", "--q-from", str(path), "--json")
        assert via["q"] == pytest.approx(q) and via["worst_case"] == direct["worst_case"]


@pytest.mark.parametrize(
    ("content", "words"),
    [
        ("not json", "is not JSON"),
        (json.dumps({"x": 1}), "holds no q"),
        (json.dumps({"q": ["a"]}), "holds no q"),
    ],
)
def test_q_from_refuses_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, words: str
) -> None:
    path = tmp_path / "bad.json"
    path.write_text(content)
    code, out, err = run(capsys, "audit", "planar_3r", "--q-from", str(path))
    assert code == 2 and words in err and err.count("\n") == 1 and not out


def test_q_from_and_q_together_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "q.json"
    path.write_text(json.dumps({"q": [0, 0, 0]}))
    code, _, err = run(capsys, "audit", "planar_3r", "--q-from", str(path), "--q", "0,0,0")
    assert code == 2 and "not two of them" in err


def test_a_revolute_value_beyond_two_pi_suggests_degrees(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, _, err = run(capsys, "audit", "panda", "--q", "0,30,0,-90,0,90,45")
    assert code == 2 and "is it in degrees?" in err
    code, _, err = run(capsys, "audit", "panda", "--q", "0,2.5,0,-1,0,1,0")
    assert code == 2 and "outside its limits" in err and "degrees" not in err


def test_dead_ends_suggest_the_next_command(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "optimize", "srs_7r")
    assert code == 0 and "next: the same command with --task position" in out
    code, out, _ = run(capsys, "audit", "ur5")
    assert code == 0 and "no redundancy" in out and "next: the same command with --task" in out
    code, out, _ = run(capsys, "audit", "planar_3r", "--task", "position")
    assert code == 0 and "next: a smaller task" in out


def test_joint_values_carry_their_own_units(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "optimize", "planar_3r", "--effort", "0.05")
    assert code == 0
    assert out.splitlines()[2].split()[-1] == "unit" and "rad or m" not in out
    margin = next(line for line in out.splitlines() if line.startswith("smallest joint margin"))
    assert margin.endswith(" rad")
