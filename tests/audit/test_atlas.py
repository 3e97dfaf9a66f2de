"""The committed atlas (docs/atlas.md) must be what `ftarm atlas` computes today."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

from ftarm import atlas
from ftarm.cli import main

ATLAS = Path(__file__).resolve().parents[2] / "docs" / "atlas.md"

#: Arms cheap enough to recompute in the test suite (the full check is `ftarm atlas --check`).
FAST = ("planar_3r", "planar_3r_isotropic", "planar_4r", "spatial_4r", "ur5")


@functools.cache
def rows_of(name: str) -> tuple[atlas.AtlasRow, ...]:
    """One arm's rows, computed once for the module (rows are frozen; each arm's rows are
    computed alone, so the rows of several arms are the concatenation)."""
    return tuple(atlas.atlas_rows([name]))


def test_committed_atlas_names_the_current_registry() -> None:
    text = ATLAS.read_text(encoding="utf-8")
    assert atlas.registry_digest() in text, "registry changed: rerun `ftarm atlas`"
    for name in atlas.registry():
        for task in atlas.tasks_for(name):
            assert f"| {name} | {task} |" in text, f"{name} {task} missing: rerun `ftarm atlas`"


@pytest.mark.slow
@pytest.mark.parametrize("name", FAST)
def test_committed_rows_are_reproduced(name: str) -> None:
    text = ATLAS.read_text(encoding="utf-8")
    assert atlas.stale_lines(text, list(rows_of(name))) == []


@pytest.mark.slow
def test_rows_are_consistent() -> None:
    for row in rows_of("planar_3r_isotropic") + rows_of("ur5"):
        assert 0 <= row.efficiency <= 1 + 1e-9
        assert row.best_index <= row.ideal + 1e-9
        if row.ideal == 0:
            assert row.best_worst_case == 0 and row.best_q == ()
        else:
            assert row.best_worst_case >= row.workspace_median


def test_check_fails_on_a_stale_page(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "atlas.md").write_text(
        ATLAS.read_text(encoding="utf-8").replace("| 0.5774 |", "| 0.6 |")
    )
    # planar_3r_isotropic's row holds 0.5774 too, and is the cheapest row of the page.
    assert (
        main(["atlas", "--robots", "planar_3r_isotropic", "--out", str(tmp_path), "--check"]) == 1
    )
    assert "stale" in capsys.readouterr().out


@pytest.mark.slow
def test_check_passes_on_the_committed_page(capsys: pytest.CaptureFixture[str]) -> None:
    # The cheapest arm of the page (the page is checked row by row; any arm shows it passes).
    assert (
        main(["atlas", "--robots", "planar_3r_isotropic", "--out", str(ATLAS.parent), "--check"])
        == 0
    )
    assert "up to date" in capsys.readouterr().out


def _row(**modes: object) -> atlas.AtlasRow:
    fields: dict = dict(
        robot="planar_3r",
        task="planar",
        m=2,
        n=3,
        length=1.0,
        ideal=0.5774,
        best_worst_case=0.2357,
        best_q=(0.1, 0.2, 0.3),
        critical_joint="joint1",
        efficiency=1.0,
        best_index=0.5774,
        workspace_median=0.0515,
    )
    return atlas.AtlasRow(**{**fields, **modes})


def test_failure_mode_columns_are_checked() -> None:
    row = _row(free_worst_case=0.05612, speed_healthy=1.155, speed_after_lock=0.5774)
    page = atlas.render([row])
    assert "| planar_3r | planar | 0.05612 | 1.155 | 0.5774 |  |" in page
    assert atlas.stale_lines(page, [row]) == []
    changed = _row(free_worst_case=0.06, speed_healthy=1.155, speed_after_lock=0.5774)
    assert atlas.stale_lines(page, [changed]) == [atlas.modes_line(changed)]
    emptied = _row(speed_healthy=1.155, speed_after_lock=0.5774, modes_note="no inertias")
    assert atlas.stale_lines(page, [emptied]) == [atlas.modes_line(emptied)]


def test_an_arm_without_inertias_or_velocity_limits_gets_empty_cells(tmp_path: Path) -> None:
    from ftarm import load_arm

    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-2" upper="2" effort="1" velocity="0"/></joint>'
        for i in range(3)
    )
    links = "".join(f'<link name="l{i}"/>' for i in range(4))
    path = tmp_path / "bare.urdf"
    path.write_text(f'<robot name="bare">{links}{joints}</robot>')
    arm = load_arm(str(path), task="x,y")
    modes = atlas.failure_modes_at(arm, [0.1, 0.5, -0.4])
    assert modes == {"modes_note": "no inertias, no velocity limits"}
    row = _row(**modes)
    line = "| planar_3r | planar |  |  |  | no inertias, no velocity limits |"
    assert line in atlas.render([row])
    panda = load_arm("panda", task="position")
    q = panda.pose("ready")
    full = atlas.failure_modes_at(panda, q)
    assert full["modes_note"] == "" and full["speed_after_lock"] < full["speed_healthy"]
    from ftarm.failure.modes import audit_failure_mode

    assert full["free_worst_case"] == pytest.approx(audit_failure_mode(panda, q, "free").worst_case)
