"""Every capped count has its ``--max-...`` option (ftarm/cli/caps.py): the cap refuses in one
line that names the option, and the same input with the option raised gets past the cap.

What comes after the cap is the run itself; to keep these tests cheap, the raised runs meet an
output file that exists (refused without --force, after every count check), so reaching that
refusal proves the cap let them through.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from cli_helpers import assert_one_line_error, run

import ftarm.executor
from ftarm.cli import caps
from ftarm.exceptions import ExecutorError
from ftarm.executor import DaskExecutor, max_local_workers


def _targets(folder: Path) -> str:
    path = folder / "targets.csv"
    path.write_text("x,y,z\n0.4,0,0.4\n", encoding="utf-8")
    return str(path)


def _existing(folder: Path, name: str) -> str:
    out = folder / "out"
    out.mkdir()
    (out / name).write_text("an earlier run's\n", encoding="utf-8")
    return str(out)


#: (cap, the command line before the count, the name of an output file of that command).
COMMANDS: list[tuple[caps.CountCap, tuple[str, ...], str]] = [
    (caps.ANGLES, ("reach", "panda", "--targets", "{targets}"), "panda_reach.csv"),
    (caps.BISECTIONS, ("reach", "panda", "--targets", "{targets}"), "panda_reach.csv"),
    (caps.STARTS, ("reach", "panda", "--targets", "{targets}"), "panda_reach.csv"),
    (caps.MAP_SAMPLES, ("map", "panda", "--task", "position"), "panda_map.csv"),
    (
        caps.WAYPOINTS,
        ("plan", "planar_3r", "--path", "circle", "--size", "0.2"),
        "planar_3r_plan.csv",
    ),
    (
        caps.FAILURE_TIMES,
        ("plan", "planar_3r", "--path", "circle", "--size", "0.2"),
        "planar_3r_plan.csv",
    ),
]


@pytest.mark.parametrize(("cap", "head", "output"), COMMANDS, ids=lambda x: getattr(x, "name", ""))
def test_a_count_over_its_cap_is_refused_and_its_max_option_lets_it_through(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    cap: caps.CountCap,
    head: tuple[str, ...],
    output: str,
) -> None:
    assert cap.default is not None
    over = str(cap.default + 1)
    argv = [a.replace("{targets}", _targets(tmp_path)) for a in head]
    argv += [cap.option, over, "--out", _existing(tmp_path, output)]
    status, out, err = run(capsys, *argv)
    assert status == 2 and out == ""
    assert_one_line_error(err)
    assert f"{cap.option} {over} is over the cap of {cap.default:,}" in err
    assert f"raise {cap.max_option}" in err

    status, out, err = run(capsys, *argv, cap.max_option, over)
    assert status == 2 and out == ""
    assert_one_line_error(err)
    assert "over the cap" not in err
    assert f"{output} exists" in err  # past every count check, at the outputs


def test_the_caps_are_one_table() -> None:
    """Each capped option has one cap, and each cap its own --max- option."""
    table = [v for v in vars(caps).values() if isinstance(v, caps.CountCap)]
    assert len({c.max_option for c in table}) == len(table)
    assert {c.name for c in table} >= {c.name for c, _, _ in COMMANDS} | {"workers"}
    assert caps.WORKERS.max_option == "--max-workers"


@pytest.mark.slow  # the audit loads its compiled kernels before it opens the executor
def test_workers_over_the_machines_cap_are_refused_and_max_workers_lets_them_through(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    over = max_local_workers() + 1
    argv = ("audit", "planar_3r", "--samples", "10", "--workers", str(over))
    status, _, err = run(capsys, *argv)
    assert status == 2
    assert_one_line_error(err)
    assert f"--workers {over} is over the cap of {over - 1} worker processes" in err
    assert "raise --max-workers" in err

    asked: list[dict[str, Any]] = []

    def open_executor(workers: Any, scheduler: Any, **kwargs: Any) -> Any:
        asked.append({"workers": workers, "scheduler": scheduler, **kwargs})
        raise ExecutorError("no cluster in this test")

    monkeypatch.setattr(ftarm.executor, "open_executor", open_executor)
    status, _, err = run(capsys, *argv, "--max-workers", str(over))
    assert err.strip() == "ftarm: error: no cluster in this test"
    assert [(a["workers"], a["max_workers"]) for a in asked] == [(over, over)]


def test_a_raised_max_workers_starts_that_many(monkeypatch: pytest.MonkeyPatch) -> None:
    """The library cuts a local cluster to 4 per core unless ``max_workers`` says more."""
    started: list[int] = []

    class Cluster:
        def __init__(self, *, n_workers: int, **kwargs: object) -> None:
            started.append(n_workers)
            raise RuntimeError("no cluster in this test")

    class Distributed:
        LocalCluster = Cluster

    monkeypatch.setattr(ftarm.executor, "_import_distributed", lambda: Distributed)
    over = max_local_workers() + 1
    for cap in (None, over):
        with pytest.raises(Exception, match=r"no cluster|did not start"):
            DaskExecutor.local(over, max_workers=cap)
    assert started == [over - 1, over]
