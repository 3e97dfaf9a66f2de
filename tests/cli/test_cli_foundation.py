"""Tests of the foundation commands of the command line: ``paper``, ``design``, ``--version``.

The command line is run in-process through ``ftarm.cli.main(argv)``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from cli_helpers import assert_one_line_error, run

import ftarm

# --------------------------------------------------------------------------------------------
# paper
# --------------------------------------------------------------------------------------------


def test_paper_text(capsys):
    status, out, err = run(capsys, "paper")
    assert status == 0
    assert "all checks pass" in out
    assert "FAIL" not in out
    assert "NOT CONFIRMED" not in out
    assert "Traceback" not in err
    for eq in ("16-19", "20-21", "22", "23-24"):
        assert eq in out
    # The stated optimum of eq. (16) shows in the table.
    assert "0.577350269" in out


def test_paper_json(capsys):
    status, out, _ = run(capsys, "paper", "--json")
    assert status == 0
    payload = json.loads(out)  # exactly one JSON object, nothing else on stdout
    assert isinstance(payload, dict)
    assert {"examples", "errata"} <= set(payload)
    assert payload["ok"] is True
    stated_by_size = {(2, 3): math.sqrt(1 / 3), (2, 4): math.sqrt(1 / 2), (3, 4): 0.5}
    assert len(payload["examples"]) >= 4
    for e in payload["examples"]:
        assert {"equation", "m", "n", "stated", "computed", "ok"} <= set(e)
        assert e["ok"] is True
        stated = stated_by_size[(e["m"], e["n"])]
        assert e["stated"] == pytest.approx(stated, abs=1e-15)
        assert len(e["computed"]) == e["n"]
        np.testing.assert_allclose(e["computed"], stated, atol=1e-12)
    assert len(payload["errata"]) >= 4
    for entry in payload["errata"]:
        assert entry["holds"] is True


def test_paper_json_max_n(capsys):
    status, out, _ = run(capsys, "paper", "--json", "--max-n", "4")
    assert status == 0
    payload = json.loads(out)
    assert max(r["n"] for r in payload["bound"]) == 4
    for r in payload["bound"]:
        assert r["givens_worst_case"] == pytest.approx(r["ideal"], abs=1e-12)


# --------------------------------------------------------------------------------------------
# design
# --------------------------------------------------------------------------------------------


def test_design_json(capsys):
    status, out, _ = run(capsys, "design", "3", "4", "--json")
    assert status == 0
    payload = json.loads(out)
    assert {"vt", "jacobian", "sweeps", "worst_case", "ideal", "efficiency"} <= set(payload)
    vt = np.array(payload["vt"])
    J = np.array(payload["jacobian"])
    assert vt.shape == (4, 4)
    assert J.shape == (3, 4)
    np.testing.assert_allclose(vt @ vt.T, np.eye(4), atol=1e-12)
    np.testing.assert_array_equal(J, vt[:3])
    assert payload["ideal"] == pytest.approx(0.5, abs=1e-15)
    assert payload["worst_case"] == pytest.approx(0.5, abs=1e-12)
    assert payload["efficiency"] == pytest.approx(1.0, abs=1e-11)
    assert isinstance(payload["sweeps"], int) and payload["sweeps"] >= 1
    # The printed worst case is the worst case of the printed Jacobian.
    worst = min(np.linalg.svd(np.delete(J, f, axis=1), compute_uv=False)[2] for f in range(4))
    assert worst == pytest.approx(payload["worst_case"], abs=1e-12)


@pytest.mark.slow
def test_design_json_seed_and_failures(capsys):
    _, out_a, _ = run(capsys, "design", "2", "5", "--seed", "7", "--json")
    _, out_b, _ = run(capsys, "design", "2", "5", "--seed", "7", "--json")
    _, out_c, _ = run(capsys, "design", "2", "5", "--seed", "8", "--json")
    a, b, c = json.loads(out_a), json.loads(out_b), json.loads(out_c)
    assert a["vt"] == b["vt"]
    assert a["vt"] != c["vt"]
    status, out, _ = run(capsys, "design", "2", "5", "--failures", "2", "--json")
    assert status == 0
    d = json.loads(out)
    assert len(d["subsets"]) == 10
    assert d["ideal"] == pytest.approx(math.sqrt(1 / 2), abs=1e-15)
    assert d["worst_case"] <= d["ideal"] + 1e-12


def test_design_text(capsys):
    status, out, _ = run(capsys, "design", "2", "3")
    assert status == 0
    assert "worst case 0.577350269" in out
    assert "ideal 0.577350269" in out


def test_design_bad_sizes(capsys):
    status, out, err = run(capsys, "design", "4", "3")
    assert status == 2
    assert out == ""
    assert_one_line_error(err)


def test_design_not_a_number(capsys):
    status, out, err = run(capsys, "design", "x", "4")
    assert status == 2
    assert out == ""
    assert_one_line_error(err)


def test_design_does_not_converge(capsys):
    status, out, err = run(capsys, "design", "6", "60", "--max-sweeps", "1", "--json")
    assert status == 1
    assert out == ""
    assert_one_line_error(err)
    assert "spread" in err


def test_unknown_command(capsys):
    status, _, err = run(capsys, "no-such-command")
    assert status == 2
    assert_one_line_error(err)


# --------------------------------------------------------------------------------------------
# version and help
# --------------------------------------------------------------------------------------------


def test_version(capsys):
    status, out, _ = run(capsys, "--version")
    assert status == 0
    assert ftarm.__version__ in out
    assert "ftarm" in out


def test_design_help(capsys):
    status, out, _ = run(capsys, "design", "--help")
    assert status == 0
    for option in ("--seed", "--failures", "--tol", "--max-sweeps", "--json"):
        assert option in out
    assert "M" in out and "N" in out


def test_top_level_help(capsys):
    status, out, _ = run(capsys, "--help")
    assert status == 0
    assert "paper" in out and "design" in out
