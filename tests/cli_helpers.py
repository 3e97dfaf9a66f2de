"""Helpers shared by the tests that drive the command line in-process."""

from __future__ import annotations

import contextlib
import json
import signal
from collections.abc import Iterator

import pytest

from ftarm.cli import main

#: The measures' keys every ``--json`` output carries (the foundation's JSON contract).
CONTRACT_KEYS = {
    "m",
    "n",
    "sigma",
    "locked_sigma_min",
    "worst_case",
    "critical_joint",
    "index",
    "ideal",
    "efficiency",
    "range_share",
    "null_share",
    "relative_manipulability",
}

#: The identity keys of every output about an arm.
IDENTITY_KEYS = {"robot", "tip", "task", "length", "joint_names", "q"}


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """Run ``ftarm ARGV`` in-process; return (exit status, stdout, stderr)."""
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    """Run a ``--json`` command that must succeed; return its one JSON object."""
    status, out, err = run(capsys, *argv)
    assert status == 0, err
    payload = json.loads(out)  # exactly one JSON document, nothing else on stdout
    assert isinstance(payload, dict)
    assert "Traceback" not in err
    return payload


def assert_one_line_error(err: str) -> None:
    """stderr holds exactly one line, ``ftarm: error: ...``, and no traceback."""
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("ftarm: error:"), err
    assert "Traceback" not in err


@contextlib.contextmanager
def terminal_dispositions() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP as a terminal gives them to a command, for a test that
    raises one in this process. A suite started with ``nohup`` or as a background job
    (``... &``) inherits SIGINT and SIGHUP ignored, and ftarm leaves an ignored signal
    ignored on purpose (``ftarm.cli.stops``), so such a test would see no stop."""
    names = [n for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n)]
    before = {}
    for name in names:
        signum = getattr(signal, name)
        default = signal.default_int_handler if signum == signal.SIGINT else signal.SIG_DFL
        before[signum] = signal.signal(signum, default)
    try:
        yield
    finally:
        for signum, handler in before.items():
            signal.signal(signum, handler)
