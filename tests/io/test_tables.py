"""Tests of ftarm.io.tables: workspace tables as CSV and Parquet, written chunk by chunk."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cli_helpers import run, run_json

from ftarm import audit_workspace, load_arm
from ftarm.exceptions import InvalidInputError, OutputError
from ftarm.io.tables import read_workspace_table, workspace_table


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_workspace_table_round_trips(tmp_path: Path, fmt: str) -> None:
    arm = load_arm("planar_4r")
    path = tmp_path / f"ws.{fmt}"
    with workspace_table(path, arm.joint_names, format=fmt) as sink:  # type: ignore[arg-type]
        result = audit_workspace(arm, 300, seed=4, chunk=64, sink=sink)
    table = read_workspace_table(path)
    assert list(table) == [*arm.joint_names, "worst_case", "index", "critical_joint"]
    Q = np.column_stack([table[name] for name in arm.joint_names])
    rtol = 0 if fmt == "parquet" else 1e-8  # Parquet keeps every bit, CSV 9 significant digits
    np.testing.assert_allclose(Q, arm.sample(300, seed=4), rtol=rtol, atol=0)
    np.testing.assert_allclose(table["worst_case"], result.worst_case, rtol=rtol, atol=0)
    np.testing.assert_allclose(table["index"], result.index, rtol=rtol, atol=0)
    names = np.array(arm.joint_names)[result.critical]
    np.testing.assert_array_equal(table["critical_joint"].astype(str), names)


def test_csv_quotes_odd_joint_names(tmp_path: Path) -> None:
    class Chunk:
        critical = np.array([0])
        worst_case = np.array([0.1])
        index = np.array([0.05])

    path = tmp_path / "odd.csv"
    with workspace_table(path, ['a,"b"', "c"]) as sink:
        sink(np.array([[0.5, -0.5]]), Chunk())
    table = read_workspace_table(path)
    assert list(table)[:2] == ['a,"b"', "c"]
    assert table["critical_joint"].tolist() == ['a,"b"']


def test_table_errors(tmp_path: Path) -> None:
    with (
        pytest.raises(InvalidInputError, match="unknown table format"),
        workspace_table(
            tmp_path / "x.h5",
            ["a"],
            format="hdf5",  # type: ignore[arg-type]
        ),
    ):
        pass
    existing = tmp_path / "ws.parquet"
    existing.write_bytes(b"keep")
    with pytest.raises(OutputError), workspace_table(existing, ["a"], format="parquet"):
        pass
    assert existing.read_bytes() == b"keep"


def test_cli_parquet(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = run_json(
        capsys, "audit", "planar_4r", "--samples", "200", "--format", "parquet", "--out",
        str(tmp_path), "--json",
    )  # fmt: skip
    assert out["table"] == str(tmp_path / "planar_4r_workspace.parquet")
    assert out["table_format"] == "parquet" and "csv" not in out
    table = read_workspace_table(out["table"])
    assert len(table["worst_case"]) == 200
    assert float(np.median(table["worst_case"])) == pytest.approx(
        out["worst_case"]["p50"], rel=1e-12
    )
    code, _, err = run(capsys, "audit", "planar_4r", "--format", "parquet")
    assert code == 2 and "--format goes with --samples" in err
