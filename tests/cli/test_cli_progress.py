"""Long runs: the size announced before the work, and bars with the time elapsed and left."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_helpers import run

from ftarm.arm.registry import get_spec
from ftarm.cli.options import _Bar, clock


@pytest.mark.parametrize(
    ("seconds", "text"), [(0, "0:00"), (5.4, "0:05"), (65, "1:05"), (3725, "1:02:05"), (-1, "0:00")]
)
def test_clock(seconds: float, text: str) -> None:
    assert clock(seconds) == text


def test_the_bar_estimates_the_stage_from_its_first_chunk(capsys: pytest.CaptureFixture) -> None:
    with _Bar(4, "work") as bar:
        bar.update(1)
        assert bar._times(None).startswith("elapsed 0:0")
        bar.update(3)
    err = capsys.readouterr().err.splitlines()
    # stderr is no terminal here: click prints the label, then the label with the estimate
    assert err[0] == "work"
    assert err[1].startswith("work: estimated ~") and "(the first 1 of 4 took " in err[1]


def test_a_bar_made_late_counts_from_its_stage_start(capsys: pytest.CaptureFixture) -> None:
    import time

    with _Bar(10, "late", started=time.perf_counter() - 120) as bar:
        bar.update(5)  # 120 s for half: about 4 minutes in all
    err = capsys.readouterr().err
    assert "late: estimated ~4:0" in err and "took 120." in err


def test_a_one_chunk_run_says_no_estimate(capsys: pytest.CaptureFixture) -> None:
    with _Bar(3, "once") as bar:
        bar.update(3)
    assert "estimated" not in capsys.readouterr().err


@pytest.mark.slow  # a small map
def test_map_announces_its_size_before_it_starts(
    capsys: pytest.CaptureFixture, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)  # on a terminal (off one: no line)
    urdf = str(get_spec("spatial_4r").urdf)
    status, out, err = run(
        capsys, "map", "--urdf", urdf, "--name", "small", "--task", "position",
        "--region", "0.2:0.4,-0.1:0.1,0.2:0.4", "--cube-size", "0.1", "--samples", "40000",
        "--polish", "0", "--out", str(tmp_path),
    )  # fmt: skip
    assert status == 0, err
    announce = err.index("small: map of 8 cubes x 40,000 samples")
    assert announce < err.index("small: sampling")  # said before the work
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "small_map.csv",
        "small_map.json",
        "small_map.png",
    ]
    assert out.startswith("small: worst-case map")
