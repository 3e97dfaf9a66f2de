"""Stop signals the run's own code swallowed still stop it, with nothing written.

The reliability matrix sends real signals to real processes (``tests/reliability_cases.py``,
section 5); these tests make the rare case certain: the SIGTERM arrives, its exception is
eaten below the command line (as happened about once in twelve runs on Python 3.10 while a
workspace audit wrote its CSV), and the run must still end with status 143 and leave nothing.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import ftarm.audit.figures
import ftarm.io.tables
from ftarm.cli import main
from ftarm.cli.stops import _RECEIVED, Terminated, raise_if_stopped, stopping_signals


def _swallowed_sigterm() -> None:
    """What careless code below ftarm does: a stop arrives and its exception is eaten."""
    with contextlib.suppress(BaseException):  # the point of the test
        signal.raise_signal(signal.SIGTERM)


def _audit(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, list[str]]:
    status = main(["audit", "planar_3r", "--samples", "50000", "--out", str(tmp_path / "new")])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    return status, err


def test_a_stop_swallowed_while_the_csv_is_written_stops_at_the_next_chunk(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    real = ftarm.io.tables.workspace_table
    calls = []

    @contextlib.contextmanager
    def swallowing(*args: Any, **kwargs: Any) -> Iterator[Any]:
        with real(*args, **kwargs) as sink:

            def write(Q: Any, chunk: Any) -> None:
                calls.append(len(Q))
                if len(calls) == 1:
                    _swallowed_sigterm()
                sink(Q, chunk)

            yield write

    monkeypatch.setattr(ftarm.io.tables, "workspace_table", swallowing)
    status, err = _audit(tmp_path, capsys)
    assert status == 128 + signal.SIGTERM
    assert err[-1] == "ftarm: error: stopped by SIGTERM"
    assert len(calls) < 4  # 50,000 poses are 4 chunks: it stopped at the next one
    assert not (tmp_path / "new").exists()


@pytest.mark.slow
def test_a_stop_swallowed_after_the_last_chunk_publishes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    real = ftarm.audit.figures.workspace_figure

    def swallowing(*args: Any, **kwargs: Any) -> Any:
        out = real(*args, **kwargs)
        _swallowed_sigterm()
        return out

    monkeypatch.setattr(ftarm.audit.figures, "workspace_figure", swallowing)
    status, err = _audit(tmp_path, capsys)
    assert status == 128 + signal.SIGTERM
    assert err[-1] == "ftarm: error: stopped by SIGTERM"
    assert not (tmp_path / "new").exists()  # the CSV and the figure were written, then removed


@pytest.mark.slow
def test_a_swallowed_ctrl_c_is_an_interrupt(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    real = ftarm.audit.figures.workspace_figure

    def swallowing(*args: Any, **kwargs: Any) -> Any:
        with contextlib.suppress(BaseException):
            signal.raise_signal(signal.SIGINT)
        return real(*args, **kwargs)

    monkeypatch.setattr(ftarm.audit.figures, "workspace_figure", swallowing)
    status, err = _audit(tmp_path, capsys)
    assert status == 128 + signal.SIGINT
    assert err[-1] == "ftarm: error: interrupted"
    assert not (tmp_path / "new").exists()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def test_the_record_lasts_one_run_only() -> None:
    with stopping_signals(), pytest.raises(Terminated):
        signal.raise_signal(signal.SIGTERM)
    assert _RECEIVED == []
    raise_if_stopped()  # nothing recorded outside a run
    with stopping_signals():
        raise_if_stopped()  # a new run starts clean


#: The map's sampling stage is chunks of 65,536 poses, each one compiled call of about a
#: second that tips, Jacobians and measures every pose; the run is this many chunks long.
_CHUNKS = 64


def _map_in_kernels(work: Path, samples: int) -> Any:
    """A real ``ftarm map`` whose sampling stage lasts ``samples / 65,536`` compiled calls."""
    from reliability_cases import spawn

    return spawn(
        "map",
        "panda",
        "--task",
        "position",
        "--no-collisions",
        "--cube-size",
        "0.2",
        "--samples",
        str(samples),
        "--out",
        "out",
        cwd=work,
    )


def _computing(work: Path, proc: Any) -> bool:
    """Wait until the run has finished its first chunk of samples and is inside the next
    ones (its progress line gives the estimate then); False if it ended first."""
    import time

    from reliability_cases import HANG

    deadline = time.monotonic() + HANG  # a guard against a hang, not a timing assumption
    while "sampling poses: estimated" not in (work / "stderr.txt").read_text():
        if proc.poll() is not None:
            return False
        assert time.monotonic() < deadline, "the map never started sampling"
        time.sleep(0.05)
    return proc.poll() is None


@pytest.mark.slow
@pytest.mark.parametrize(
    ("signum", "line"),
    [
        (signal.SIGTERM, "ftarm: error: stopped by SIGTERM"),
        (signal.SIGINT, "ftarm: error: interrupted"),
    ],
)
def test_a_real_signal_inside_the_maps_compiled_calls_is_the_stop(
    tmp_path: Path, signum: int, line: str
) -> None:
    """A real process, a real signal, while nearly all of the run's time is spent inside
    numba calls: the stop comes out as the stop (130/143), in one line, and nothing is left
    (numba's dispatcher had turned it into "chunk N failed: SystemError")."""
    samples = _CHUNKS << 16
    for _ in range(3):  # a run that ended before the signal is retried four times longer
        work = tmp_path / f"samples-{samples}"
        work.mkdir()
        proc = _map_in_kernels(work, samples)
        try:
            ready = _computing(work, proc)
            if ready:
                proc.send_signal(signum)
            proc.wait(600)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        if ready or proc.returncode != 0:
            break
        samples *= 4
    else:
        raise AssertionError("every map ended before the signal")
    err = (work / "stderr.txt").read_text()
    lines = [x for x in err.splitlines() if x.strip()]
    assert proc.returncode == 128 + signum, (proc.returncode, err)
    assert lines[-1] == line, err
    progress = ("panda: sampling poses", "ftarm: compiling kernels", "ftarm: compiled in")
    assert all(x.startswith(progress) for x in lines[:-1]), err  # nothing else: one line
    assert not (work / "out").exists()
