"""An allocation that fails names what was large, how large, and the option that makes it
smaller (``ftarm.exceptions.allocating`` at the sites whose sizes ftarm knows)."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_helpers import run

import ftarm.audit.audit
import ftarm.workmap.binning
from ftarm.exceptions import FtarmError, OutOfMemoryError, allocating, format_bytes


def test_allocating_turns_a_memory_error_into_one_that_names_the_quantity() -> None:
    things = allocating("the things: 3e+09 x 8 bytes", 2.4e10, "ask for fewer `things`")
    with pytest.raises(OutOfMemoryError) as caught, things:
        raise MemoryError("Unable to allocate 22.4 GiB for an array")
    message = str(caught.value)
    assert message == (
        "not enough memory for the things: 3e+09 x 8 bytes (about 24 GB); ask for fewer `things`"
    )
    assert caught.value.nbytes == 2.4e10
    assert isinstance(caught.value, FtarmError) and isinstance(caught.value, MemoryError)
    assert isinstance(caught.value.__cause__, MemoryError)


@pytest.mark.parametrize(
    ("nbytes", "text"),
    [(0, "0 bytes"), (999, "999 bytes"), (1000, "1 kB"), (1.78e11, "178 GB"), (4e21, "4e+03 EB")],
)
def test_bytes_are_written_in_their_largest_unit(nbytes: float, text: str) -> None:
    assert format_bytes(nbytes) == text


class _NumpyShort:
    """NumPy, except that ``empty`` of ``size`` elements fails as NumPy does without memory."""

    def __init__(self, size: int) -> None:
        self._size = size

    def empty(self, shape: Any, *args: Any, **kwargs: Any) -> Any:
        if shape == self._size:
            raise MemoryError(f"Unable to allocate for an array with shape ({shape},)")
        return np.empty(shape, *args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(np, name)


def test_a_workspace_audit_without_memory_names_its_poses_and_samples(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(ftarm.audit.audit, "np", _NumpyShort(40_000_000))
    status, out, err = run(capsys, "audit", "planar_3r", "--samples", "40000000")
    assert status == 2 and out == ""
    assert [x for x in err.splitlines() if x.strip()] == [
        "planar_3r: auditing 40000000 poses",  # its progress bar's label
        "ftarm: error: not enough memory for the workspace audit's results: 4e+07 poses x 25 "
        "bytes (about 1 GB); ask for fewer --samples",
    ]


@pytest.mark.slow
def test_a_map_without_memory_names_its_cells_and_the_cube_size(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def short(self: Any, count: int, n: int) -> None:
        raise MemoryError(f"Unable to allocate for an array with shape ({count}, 3, {n})")

    monkeypatch.setattr(ftarm.workmap.binning._Best, "__init__", short)
    status, out, err = run(
        capsys,
        "map",
        "planar_3r",
        "--region",
        "-1:1,-1:1,-0.01:0.01",
        "--cube-size",
        "0.001",
        "--max-cells",
        "100000000",
        "--no-collisions",
        "--out",
        str(tmp_path / "out"),
    )
    assert status == 2 and out == ""
    lines = [x for x in err.splitlines() if x.strip()]
    assert lines[-1] == (
        "ftarm: error: not enough memory for the map's 8e+07 cells x 5 poses of 3 joints "
        "(about 15.6 GB); use larger cells (--cube-size) or a smaller --region"
    )
    assert not (tmp_path / "out").exists()


# The child limits its address space, then becomes ftarm: a real allocation fails for real.
_LIMITED = (
    "import os, resource, sys\n"
    "resource.setrlimit(resource.RLIMIT_AS, (int(sys.argv[1]), int(sys.argv[1])))\n"
    "os.execv(sys.executable, [sys.executable, '-m', 'ftarm', *sys.argv[2:]])\n"
)


@pytest.mark.slow
@pytest.mark.skipif(not hasattr(resource, "RLIMIT_AS"), reason="no address-space limit here")
def test_a_real_map_too_large_for_the_memory_says_how_large(tmp_path: Path) -> None:
    """5e8 cubes of 2 mm need about 178 GB; the process may have 8 GB of address space."""
    argv = ["map", "panda", "--task", "position", "--no-collisions", "--region"]
    argv += ["-1:1,-1:1,0:1", "--cube-size", "0.002", "--max-cells", "1000000000"]
    done = subprocess.run(
        [sys.executable, "-c", _LIMITED, str(8 * 10**9), *argv, "--out", "out"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=900,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    lines = [x for x in done.stderr.splitlines() if x.strip()]
    assert done.returncode == 2, done.stderr
    assert lines[-1] == (
        "ftarm: error: not enough memory for the map's 5e+08 cells x 5 poses of 7 joints "
        "(about 178 GB); use larger cells (--cube-size) or a smaller --region"
    ), done.stderr
    assert not (tmp_path / "out").exists()
