"""Every output is written atomically: an interrupted run leaves the old file or none."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ftarm.exceptions import OutputError
from ftarm.files import atomic_open, atomic_write, check_writable, dumps, prepare_folder


def test_atomic_write_replaces_and_leaves_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "out.txt"
    atomic_write(path, "one")
    atomic_write(path, "two")
    assert path.read_text() == "two"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_failed_write_keeps_the_old_file(tmp_path: Path) -> None:
    path = tmp_path / "out.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError), atomic_open(path, "w") as handle:
        handle.write("half of the new")
        raise RuntimeError("interrupted")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_existing_file_is_refused_without_force(tmp_path: Path) -> None:
    path = tmp_path / "out.txt"
    path.write_text("old")
    with pytest.raises(OutputError, match="pass `force`"):
        atomic_write(path, "new", force=False)
    assert path.read_text() == "old"


def test_unwritable_destinations(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="does not exist"):
        check_writable(tmp_path / "missing" / "out.txt")
    with pytest.raises(OutputError, match="folder"):
        check_writable(tmp_path)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="cannot create"):
        prepare_folder(blocker / "sub")


def test_dumps_is_strict_json_with_numpy_values() -> None:
    text = dumps({"a": np.float64(1.5), "b": np.arange(3), "c": np.bool_(True)})
    assert json.loads(text) == {"a": 1.5, "b": [0, 1, 2], "c": True}
    with pytest.raises(ValueError):
        dumps({"nan": float("nan")})


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_interrupted_workspace_audit_leaves_no_half_csv(tmp_path: Path, sig: int) -> None:
    """Interrupt a long CSV write; the destination never holds half a file."""
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ftarm",
            "audit",
            "panda",
            "--samples",
            "3000000",
            "--out",
            str(out),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        # A shell that starts jobs in the background (as a CI runner may) makes them ignore
        # SIGINT, and Python then never turns it into KeyboardInterrupt: restore the default.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            parts = list(out.glob(".*.part")) if out.exists() else []
            if parts and parts[0].stat().st_size > 100_000:
                break
            time.sleep(0.05)
        else:
            pytest.fail("the audit never started writing its CSV")
        os.kill(proc.pid, sig)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0
    assert not (out / "panda_workspace.csv").exists()
    assert not (out / "panda_workspace.png").exists()
    if sig == signal.SIGINT:  # a clean interrupt also removes its temporary file
        assert list(out.glob(".*.part")) == []
