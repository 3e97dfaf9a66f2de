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
import ftarm.failure.reach
import ftarm.workmap
import ftarm.workmap.binning
import ftarm.workmap.grid
from ftarm.exceptions import Allocation, FtarmError, OutOfMemoryError, allocating, format_bytes
from ftarm.executor import EmbeddedExecutor
from ftarm.workmap.grid import Grid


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


def _short_chunk(setup: Any, task: Any) -> Any:
    raise MemoryError("Unable to allocate 1.5 MiB for an array with shape (65537, 3)")


def test_a_chunk_without_memory_names_what_the_sweep_holds_beside_it() -> None:
    held = Allocation("the things: 3e+09 x 8 bytes", 2.4e10, "ask for fewer `things`")
    with pytest.raises(OutOfMemoryError) as caught:
        EmbeddedExecutor().run(
            _short_chunk, None, [1, 2], lambda i, r: None, describe=str, held=held
        )
    assert str(caught.value) == (
        "not enough memory for chunk 0 (1) beside the things: 3e+09 x 8 bytes (about 24 GB); "
        "ask for fewer `things`"
    )
    assert caught.value.exit_status == 2 and caught.value.nbytes == 2.4e10
    with pytest.raises(OutOfMemoryError) as bare:  # a sweep that holds nothing ftarm knows
        EmbeddedExecutor().run(_short_chunk, None, [7], lambda i, r: None, describe=str)
    assert str(bare.value) == (
        "not enough memory for chunk 0 (7) (Unable to allocate 1.5 MiB for an array with "
        "shape (65537, 3)); ask for a smaller run, or free memory"
    )


def test_a_chunk_that_named_its_own_allocation_keeps_its_message() -> None:
    def own(setup: Any, task: Any) -> Any:
        with allocating("the chunk's grid of 1e+09 angles", 8e9, "use fewer `angles`"):
            raise MemoryError

    held = Allocation("the results", 1e6, "ask for less")
    with pytest.raises(OutOfMemoryError, match=r"^not enough memory for the chunk's grid"):
        EmbeddedExecutor().run(own, None, [0], lambda i, r: None, held=held)


def test_a_map_chunk_without_memory_is_one_line_naming_the_cells(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(ftarm.workmap, "sample_chunk", _short_chunk)
    argv = ["map", "planar_3r", "--no-collisions", "--region", "-1:1,-1:1,-0.01:0.01"]
    argv += ["--cube-size", "0.01", "--samples", "1000", "--out", str(tmp_path / "out")]
    status, out, err = run(capsys, *argv)
    assert status == 2 and out == ""
    assert [x for x in err.splitlines() if x.startswith("ftarm: error")] == [
        "ftarm: error: not enough memory for chunk 0 (poses 0-999) beside the map's 8e+04 "
        "cells x 5 poses of 3 joints (about 15.6 MB); use larger cells (--cube-size) or a "
        "smaller --region"
    ]
    assert not (tmp_path / "out").exists()


def test_reach_without_memory_names_its_lock_angle_grids(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def short(*args: Any) -> Any:
        raise MemoryError("Unable to allocate 7.5 GiB")

    argv = ["reach", "planar_3r", "--region", "0.5:0.7,0:0.2", "--cube-size", "0.1"]
    argv += ["--angles", "900", "--no-collisions", "--out", str(tmp_path / "out")]
    monkeypatch.setattr(ftarm.failure.reach, "_grid_lines", short)
    status, out, err = run(capsys, *argv)
    assert status == 2 and out == ""
    assert err.splitlines()[-1] == (
        "ftarm: error: not enough memory for a chunk's lock-angle grids: 4 targets x 3 joints "
        "x 900 lock angles (about 443 kB); use fewer lock angles (--angles) or fewer targets"
    )
    assert not (tmp_path / "out").exists()


def test_the_cell_centres_of_a_region_too_large_for_the_memory_name_the_cube_size(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    grid = Grid.over([(0, 1), (0, 1), (0, 1)], 0.001)
    monkeypatch.setattr(ftarm.workmap.grid, "np", _NumpyArangeShort())
    with pytest.raises(OutOfMemoryError) as caught:
        grid.centres()
    assert str(caught.value) == (
        "not enough memory for the 1e+09 cell centres of the region (about 80 GB); use "
        "larger cells (`cell_size`) or a smaller `region`"
    )


class _NumpyArangeShort:
    """NumPy, except that ``arange`` fails as NumPy does without memory."""

    def arange(self, *args: Any, **kwargs: Any) -> Any:
        raise MemoryError("Unable to allocate 7.45 GiB for an array with shape (1000000000,)")

    def __getattr__(self, name: str) -> Any:
        return getattr(np, name)


# The child lets the process grow by ARGV[1] bytes from the map's first chunk on, then runs
# ftarm: the chunk's own arrays fail to allocate for real.
_LIMITED_CHUNK = """\
import resource, sys
import ftarm.workmap as workmap
from ftarm.cli import main

original = workmap.sample_chunk


def vm_size():
    for line in open("/proc/self/status"):
        if line.startswith("VmSize:"):
            return int(line.split()[1]) * 1024
    raise RuntimeError("no VmSize in /proc/self/status")


def limited(setup, task):
    room = vm_size() + int(sys.argv[1])
    resource.setrlimit(resource.RLIMIT_AS, (room, resource.getrlimit(resource.RLIMIT_AS)[1]))
    return original(setup, task)


workmap.sample_chunk = limited
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.slow
@pytest.mark.skipif(
    not (hasattr(resource, "RLIMIT_AS") and Path("/proc/self/status").exists()),
    reason="no address-space limit or /proc here",
)
@pytest.mark.parametrize("room", [0, 10**6, 10**7])
def test_a_real_map_chunk_out_of_memory_is_the_one_line_naming_the_cells(
    tmp_path: Path, room: int
) -> None:
    """The address space is limited inside the first chunk of the sampling stage: its arrays
    (65536 poses) do not fit in ``room`` more bytes."""
    argv = ["map", "planar_3r", "--no-collisions", "--region=-1:1,-1:1,-0.01:0.01"]
    argv += ["--cube-size", "0.01", "--samples", "100000", "--out", "out"]
    done = subprocess.run(
        [sys.executable, "-c", _LIMITED_CHUNK, str(room), *argv],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=900,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    lines = [x for x in done.stderr.splitlines() if x.startswith("ftarm: error")]
    assert done.returncode == 2, done.stderr
    assert lines == [
        "ftarm: error: not enough memory for chunk 0 (poses 0-65535) beside the map's 8e+04 "
        "cells x 5 poses of 3 joints (about 15.6 MB); use larger cells (--cube-size) or a "
        "smaller --region"
    ], done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == []
