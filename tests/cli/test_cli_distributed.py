"""The command line on Dask: ``--workers``, ``--scheduler`` and FTARM_SCHEDULER.

A scheduler and two workers are started as a user starts them (``dask scheduler``,
``dask worker ADDRESS``, see dask_processes.py); the answers must be exactly those of the
embedded run, also when a worker is killed mid-run, and Ctrl-C must cancel the work and leave
no file behind. No assertion depends on timing; every wait is bounded.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from cli_helpers import assert_one_line_error, run, run_json
from dask_processes import DaskProcesses, dask_processes

#: Bound on one command line run on a loaded 2-core machine [s].
RUN_TIMEOUT = 900

pytestmark = [pytest.mark.cluster, pytest.mark.slow]


@pytest.fixture(scope="module")
def processes(tmp_path_factory: pytest.TempPathFactory) -> Iterator[DaskProcesses]:
    with dask_processes(tmp_path_factory.mktemp("dask")) as cluster:
        cluster.client().close()  # wait until both workers have joined
        yield cluster


def _ftarm(*args: str, **kwargs) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "ftarm", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # A shell that starts jobs in the background makes them ignore SIGINT: restore it.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        **kwargs,
    )


def _finish(proc: subprocess.Popen[str]) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=RUN_TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"ftarm did not finish in {RUN_TIMEOUT} s: {err[-2000:]}")
    return proc.returncode, out, err


def _workers_in_summary(err: str) -> dict[str, int]:
    """The chunks per worker of the ``dask: N chunk(s) ran on ...`` line."""
    line = next(ln for ln in err.splitlines() if re.match(r"dask: \d+ chunk\(s\) ran on", ln))
    return {a: int(c) for a, c in re.findall(r"(tcp://[\d.]+:\d+): (\d+)", line)}


def _wait_until_processing(client, worker: str | None = None, what: str = "a chunk") -> None:
    """Wait (bounded) until ``worker`` (or any worker) is computing an ftarm chunk."""
    deadline = time.monotonic() + RUN_TIMEOUT
    while time.monotonic() < deadline:
        busy = client.processing()
        keys = busy.get(worker, []) if worker else [k for v in busy.values() for k in v]
        if any(str(k).startswith("ftarm-chunk") for k in keys):
            return
        time.sleep(0.05)
    pytest.fail(f"the cluster never started {what}")


@pytest.mark.slow
def test_audit_on_a_user_started_cluster_prints_the_embedded_json(
    processes: DaskProcesses, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    embedded = run_json(capsys, "audit", "panda", "--samples", "400000", "--json")
    status, out, err = _finish(
        _ftarm(
            "audit",
            "panda",
            "--samples",
            "400000",
            "--scheduler",
            processes.address,
            "--json",
            cwd=tmp_path,
        )
    )
    assert status == 0, err
    assert json.loads(out) == embedded
    client = processes.client()
    try:
        workers = set(client.scheduler_info()["workers"])
    finally:
        client.close()
    ran = _workers_in_summary(err)
    assert set(ran) == workers  # both worker processes did the work, nothing ran here
    assert sum(ran.values()) == 25  # 400000 poses in chunks of 16384
    assert "loaded the compiled kernels" in err  # the numba cost is stated, not a surprise


@pytest.mark.slow
def test_killing_a_worker_mid_run_still_gives_the_embedded_answer(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ("audit", "panda", "--samples", "600000", "--seed", "3", "--json")
    with dask_processes(tmp_path / "dask") as cluster:
        client = cluster.client()
        try:
            victim = next(
                a for a, w in client.scheduler_info()["workers"].items() if w["name"] == "w0"
            )
            proc = _ftarm(*args, "--scheduler", cluster.address, cwd=tmp_path)
            _wait_until_processing(client, victim, "a chunk on the worker to kill")
            cluster.kill_worker(0)
            status, out, err = _finish(proc)
        finally:
            client.close()
    assert status == 0, err
    assert "Traceback" not in err
    assert json.loads(out) == run_json(capsys, *args)


@pytest.mark.slow
def test_ctrl_c_cancels_the_chunks_and_leaves_no_file(
    processes: DaskProcesses, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    proc = _ftarm(
        "audit",
        "panda",
        "--samples",
        "20000000",
        "--scheduler",
        processes.address,
        "--out",
        str(out),
        cwd=tmp_path,
    )
    client = processes.client()
    try:
        _wait_until_processing(client)
        os.kill(proc.pid, signal.SIGINT)
        status, _, err = _finish(proc)
        assert status == 130  # 128 + SIGINT
        assert "ftarm: error: interrupted" in err
        assert "Traceback" not in err
        # no CSV, no figure, no temporary file, and not even the folder the run planned
        assert not out.exists() or list(out.iterdir()) == []
        deadline = time.monotonic() + RUN_TIMEOUT
        while time.monotonic() < deadline:
            left = [k for v in client.processing().values() for k in v]
            if not any(str(k).startswith("ftarm-chunk") for k in left):
                break
            time.sleep(0.2)
        else:
            pytest.fail(f"chunks still running after Ctrl-C: {left[:5]}")
    finally:
        client.close()
        if proc.poll() is None:
            proc.kill()


@pytest.mark.slow
def test_atlas_through_the_environment_variable(
    processes: DaskProcesses, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    args = ["atlas", "--robots", "planar_3r,spatial_4r", "--json"]
    embedded = run_json(capsys, *args, "--out", str(tmp_path / "a"))
    status, out, err = _finish(
        _ftarm(
            *args,
            "--out",
            str(tmp_path / "b"),
            cwd=tmp_path,
            env={**os.environ, "FTARM_SCHEDULER": processes.address},
        )
    )
    assert status == 0, err
    remote = json.loads(out)
    assert remote["rows"] == embedded["rows"]
    assert (tmp_path / "b" / "atlas.md").read_text() == (tmp_path / "a" / "atlas.md").read_text()
    assert sum(_workers_in_summary(err).values()) == 2


@pytest.mark.slow
def test_local_workers_give_the_embedded_json(capsys: pytest.CaptureFixture[str]) -> None:
    args = ("audit", "panda", "--samples", "40000", "--json")
    embedded = run_json(capsys, *args)
    status, out, err = run(capsys, *args, "--workers", "2")
    assert status == 0, err
    assert json.loads(out) == embedded
    ran = _workers_in_summary(err)
    assert sum(ran.values()) == 3  # 40000 poses in chunks of 16384
    assert all(a.startswith("tcp://127.0.0.1:") for a in ran)  # loopback only


@pytest.mark.slow
def test_an_unreachable_scheduler_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(
        capsys, "audit", "panda", "--samples", "100", "--scheduler", "tcp://127.0.0.1:9"
    )
    assert status == 1 and out == ""
    assert_one_line_error(err)
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9 within 10 s" in err


def test_without_the_extra_the_cli_says_how_to_install(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)
    status, _, err = run(capsys, "audit", "panda", "--samples", "100", "--workers", "2")
    assert status == 1
    assert_one_line_error(err)
    assert 'pip install "ftarm[distributed]"' in err


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--samples", "10", "--workers", "2", "--scheduler", "tcp://x:1"], "not both"),
        (["--workers", "2"], "go with --samples"),
        (["--samples", "10", "--workers", "0"], "--workers"),
    ],
)
def test_bad_placements_are_usage_errors(
    capsys: pytest.CaptureFixture[str], args: list[str], words: str
) -> None:
    status, _, err = run(capsys, "audit", "panda", *args)
    assert status == 2
    assert_one_line_error(err)
    assert words in err
