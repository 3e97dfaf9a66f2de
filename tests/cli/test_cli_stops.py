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
from cli_helpers import terminal_dispositions

import ftarm.audit.figures
import ftarm.io.tables
from ftarm.cli import main
from ftarm.cli.stops import _RECEIVED, Terminated, raise_if_stopped, stopping_signals


@pytest.fixture(autouse=True)
def _terminal() -> Iterator[None]:
    """The signals as a terminal gives them, however the suite was started."""
    with terminal_dispositions():
        yield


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
