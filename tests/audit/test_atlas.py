"""The committed atlas (docs/atlas.md) must be what `ftarm atlas` computes today."""

from __future__ import annotations

from pathlib import Path

import pytest

from ftarm import atlas
from ftarm.cli import main

ATLAS = Path(__file__).resolve().parents[2] / "docs" / "atlas.md"

#: Arms cheap enough to recompute in the test suite (the full check is `ftarm atlas --check`).
FAST = ("planar_3r", "planar_3r_isotropic", "planar_4r", "spatial_4r", "ur5")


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
    rows = atlas.atlas_rows([name])
    assert atlas.stale_lines(text, rows) == []


@pytest.mark.slow
def test_rows_are_consistent() -> None:
    for row in atlas.atlas_rows(["planar_3r_isotropic", "ur5"]):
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
    assert main(["atlas", "--robots", "planar_3r", "--out", str(tmp_path), "--check"]) == 1
    assert "stale" in capsys.readouterr().out


@pytest.mark.slow
def test_check_passes_on_the_committed_page(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["atlas", "--robots", "planar_4r", "--out", str(ATLAS.parent), "--check"]) == 0
    assert "up to date" in capsys.readouterr().out
