"""``show --pose best`` runs the search of ``optimize`` (same seed, effort and cell): same q."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from cli_helpers import run, run_json


@pytest.mark.slow  # two searches and a scene
@pytest.mark.parametrize("seed", [0, 3])
def test_show_best_is_the_pose_optimize_finds(
    capsys: pytest.CaptureFixture, tmp_path: Path, seed: int
) -> None:
    search = ("--effort", "0.1", "--seed", str(seed))
    best = run_json(capsys, "optimize", "spatial_4r", *search, "--json")
    html = tmp_path / "best.html"
    status, out, err = run(
        capsys, "show", "spatial_4r", "--pose", "best", "--lock", "1", "--html", str(html), *search
    )
    assert status == 0, err
    found = re.search(r"at q = \[([^\]]*)\] rad", err)
    assert found is not None, err
    q = [float(v) for v in found.group(1).split(",")]
    assert q == pytest.approx(best["q"], abs=2e-6)  # printed with 6 decimals
    assert f"seed {seed}, effort 0.1" in err and "ftarm optimize" in err
    assert f"its best pose (seed {seed}, effort 0.1)" in out
    assert html.exists()


def test_show_takes_q_from_an_optimize_result(
    capsys: pytest.CaptureFixture, tmp_path: Path
) -> None:
    result = tmp_path / "best.json"
    result.write_text('{"robot": "spatial_4r", "q": [0.1, 0.2, 0.3, 0.4]}')
    html = tmp_path / "q.html"
    status, out, err = run(
        capsys, "show", "spatial_4r", "--q-from", str(result), "--lock", "2", "--html", str(html)
    )
    assert status == 0, err
    assert "spatial_4r at given q" in out and html.exists()
