"""ftarm.io.files: atomic, no-clobber writes; batches published together; strict JSON.

The same rules seen from the command line (signals, races, devices, full disks) are cases of
the reliability table (tests/reliability_cases.py, classes 5 and 6).
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import numpy as np
import pytest

from ftarm.exceptions import InvalidInputError, OutputError
from ftarm.io.files import (
    atomic_open,
    atomic_write,
    check_writable,
    dumps,
    output_batch,
    prepare_folder,
    read_input,
)


def names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_atomic_write_replaces_and_leaves_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "out.txt"
    atomic_write(path, "one")
    atomic_write(path, "two")
    assert path.read_text() == "two"
    assert names(tmp_path) == ["out.txt"]


def test_failed_write_keeps_the_old_file(tmp_path: Path) -> None:
    path = tmp_path / "out.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError), atomic_open(path, "w") as handle:
        handle.write("half of the new")
        raise RuntimeError("interrupted")
    assert path.read_text() == "old"
    assert names(tmp_path) == ["out.txt"]


def test_existing_file_is_refused_without_force(tmp_path: Path) -> None:
    path = tmp_path / "out.txt"
    path.write_text("old")
    with pytest.raises(OutputError, match="pass `force`"):
        atomic_write(path, "new", force=False)
    assert path.read_text() == "old"


def test_a_file_that_appears_meanwhile_is_not_replaced(tmp_path: Path) -> None:
    """Check-then-write is not enough: publishing itself refuses an existing name."""
    path = tmp_path / "out.txt"
    with pytest.raises(OutputError, match="exists"), atomic_open(path, "w", force=False) as h:
        h.write("mine")
        path.write_text("another run's")  # after the check, before the publication
    assert path.read_text() == "another run's"
    assert names(tmp_path) == ["out.txt"]


def test_without_hard_links_publishing_still_refuses_an_existing_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_links(src: object, dst: object) -> None:
        raise OSError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(os, "link", no_links)
    path = tmp_path / "out.txt"
    atomic_write(path, "one", force=False)
    assert path.read_text() == "one"
    other = tmp_path / "other.txt"
    with pytest.raises(OutputError, match="exists"), atomic_open(other, "w", force=False) as h:
        h.write("two")
        other.write_text("another run's")
    assert other.read_text() == "another run's"
    assert names(tmp_path) == ["other.txt", "out.txt"]


@pytest.mark.parametrize("kind", ["device", "symlink", "fifo", "folder"])
def test_force_never_replaces_anything_but_a_regular_file(tmp_path: Path, kind: str) -> None:
    target = tmp_path / "target.txt"
    target.write_text("kept")
    path = tmp_path / "out"
    if kind == "device":
        path = Path(os.devnull)
    elif kind == "symlink":
        path.symlink_to(target)
    elif kind == "fifo":
        os.mkfifo(path)
    else:
        path.mkdir()
    for force in (False, True):
        with pytest.raises(OutputError, match=r"not a regular file|is a folder"):
            atomic_write(path, "new", force=force)
    assert target.read_text() == "kept"
    if kind == "device":
        assert Path(os.devnull).is_char_device()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".part")]


def test_unwritable_destinations(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="does not exist"):
        check_writable(tmp_path / "missing" / "out.txt")
    with pytest.raises(OutputError, match="folder"):
        check_writable(tmp_path)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="cannot create"):
        prepare_folder(blocker / "sub")
    with pytest.raises(OutputError, match=r"255|name"):
        check_writable(tmp_path / ("a" * 300 + ".txt"))
    with pytest.raises(OutputError, match="cannot create"):
        prepare_folder(tmp_path / ("d" * 300) / "sub")


def test_a_long_name_within_the_limit_is_written(tmp_path: Path) -> None:
    """The temporary file's name stays short, whatever the destination's."""
    path = tmp_path / ("a" * 250 + ".txt")
    atomic_write(path, "x", force=False)
    assert path.read_text() == "x"


def test_a_full_disk_is_an_output_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import ftarm.io.files

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(ftarm.io.files.os, "fsync", full)
    with pytest.raises(OutputError, match="No space left on device; free some space"):
        atomic_write(tmp_path / "out.txt", "x")
    assert names(tmp_path) == []


def test_a_batch_is_one_outcome(tmp_path: Path) -> None:
    """New files appear when written; replacements wait for the end; a failure undoes both."""
    old = tmp_path / "old.txt"
    old.write_text("old")
    with output_batch():
        atomic_write(tmp_path / "new.txt", "new", force=False)
        atomic_write(old, "replaced", force=True)
        assert (tmp_path / "new.txt").read_text() == "new"
        assert old.read_text() == "old"
    assert old.read_text() == "replaced"
    with pytest.raises(KeyboardInterrupt), output_batch():
        atomic_write(tmp_path / "other.txt", "other", force=False)
        atomic_write(old, "again", force=True)
        raise KeyboardInterrupt
    assert names(tmp_path) == ["new.txt", "old.txt"]
    assert old.read_text() == "replaced"


def test_a_failed_batch_publishes_nothing_and_removes_its_folders(tmp_path: Path) -> None:
    out = tmp_path / "new" / "deeper"
    with pytest.raises(KeyboardInterrupt), output_batch():
        folder = prepare_folder(out)
        assert not (tmp_path / "new").exists()  # planned, not created
        check_writable(folder / "a.txt")  # a planned folder is writable
        atomic_write(folder / "a.txt", "a", force=False)
        assert out.is_dir()
        raise KeyboardInterrupt
    assert names(tmp_path) == []


def test_a_batch_that_cannot_publish_every_file_publishes_none(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match=r"b\.txt exists"), output_batch():
        atomic_write(tmp_path / "a.txt", "a", force=False)
        (tmp_path / "b.txt").write_text("another run's")
        with atomic_open(tmp_path / "b.txt", "w", force=False) as handle:
            handle.write("b")
    assert names(tmp_path) == ["b.txt"]
    assert (tmp_path / "b.txt").read_text() == "another run's"


def test_written_files_get_the_usual_permissions(tmp_path: Path) -> None:
    mask = os.umask(0o022)
    try:
        path = atomic_write(tmp_path / "out.txt", "x")
    finally:
        os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o644


def test_dumps_is_strict_json_with_numpy_values() -> None:
    text = dumps({"a": np.float64(1.5), "b": np.arange(3), "c": np.bool_(True)})
    assert json.loads(text) == {"a": 1.5, "b": [0, 1, 2], "c": True}
    with pytest.raises(ValueError):
        dumps({"nan": float("nan")})


@pytest.mark.parametrize("what", ["targets", "targets file"])
def test_read_input_names_the_file_once(tmp_path: Path, what: str) -> None:
    """``what`` may end in "file" (``"targets file"``): the message never says "file file"."""
    for path, text in ((tmp_path / "none.csv", "does not exist"), (tmp_path, "is a folder")):
        with pytest.raises(InvalidInputError, match=text) as caught:
            read_input(path, what, max_bytes=100, error=InvalidInputError)
        assert "targets file" in str(caught.value) and "file file" not in str(caught.value)
