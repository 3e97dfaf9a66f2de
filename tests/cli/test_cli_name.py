"""``--name``: the arm's name in outputs, JSON and file names instead of the file stem."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from cli_helpers import assert_one_line_error, run, run_json

from ftarm.arm.registry import get_spec

URDF = str(get_spec("spatial_4r").urdf)


def test_name_in_json_and_text(capsys: pytest.CaptureFixture) -> None:
    payload = run_json(capsys, "audit", "--urdf", URDF, "--name", "my-arm.v2", "--json")
    assert payload["robot"] == "my-arm.v2"
    status, out, _ = run(capsys, "audit", "--urdf", URDF, "--name", "my-arm.v2")
    assert status == 0 and out.startswith("my-arm.v2 at ")
    default = run_json(capsys, "audit", "--urdf", URDF, "--json")
    assert default["robot"] == Path(URDF).stem  # the file stem without --name
    assert default["worst_case"] == payload["worst_case"]


def test_name_in_file_names(capsys: pytest.CaptureFixture, tmp_path: Path) -> None:
    args = ("audit", "--urdf", URDF, "--name", "cell7", "--samples", "64", "--out", str(tmp_path))
    status, _, err = run(capsys, *args)
    assert status == 0, err
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "cell7_workspace.csv",
        "cell7_workspace.png",
    ]
    out = tmp_path / "best"
    args = ("optimize", "--urdf", URDF, "--name", "cell7", "--effort", "0.05", "--no-collisions")
    payload = run_json(capsys, *args, "--out", str(out), "--json")
    assert Path(payload["file"]).name == "cell7_best_pose.json"
    assert json.loads(Path(payload["file"]).read_text())["robot"] == "cell7"


def test_name_in_inspect_and_its_commands(capsys: pytest.CaptureFixture) -> None:
    payload = run_json(capsys, "inspect", "--urdf", URDF, "--name", "cell7", "--json")
    assert payload["robot"] == "cell7"
    assert all(f"--urdf {URDF} --name cell7 " in c for c in payload["commands"])


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("audit", "spatial_4r", "--name", "x"), "--name goes with a description file"),
        (("audit", "--urdf", URDF, "--name", "../up"), "letters, digits"),
        (("audit", "--urdf", URDF, "--name", ""), "letters, digits"),
    ],
)
def test_bad_names_are_one_line_errors(
    capsys: pytest.CaptureFixture, args: tuple[str, ...], words: str
) -> None:
    status, out, err = run(capsys, *args)
    assert status == 2 and out == ""
    assert_one_line_error(err)
    assert words in err
