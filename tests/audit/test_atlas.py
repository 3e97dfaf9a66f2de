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
