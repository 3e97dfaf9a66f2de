"""Scale-out benchmark (issue 14): the same sweeps embedded, on 1 and on 2 local Dask workers.

Run: python scripts/bench_scale.py [--samples 4000000] [--rounds 2] [--atlas ARMS] [--tasks 2000]

In one process, side by side and interleaved (best of ``--rounds`` for each):
- the workspace audit of the Panda (``--samples`` poses, chunks of 16,384);
- the atlas of a few registry arms (one chunk per arm and task);
embedded (this process, the kernels on every core), with ``--workers 1`` and ``--workers 2``
(a LocalCluster on 127.0.0.1, ``cores // workers`` kernel threads each). Every run's answer
is checked to be bit for bit the embedded one. It reports the wall time, the speed-up, the
compute time per chunk inside the workers, and the overhead per chunk (worker time not spent
computing: scheduling, transfer, merge, idle). Then the scheduler's own cost per task, from
``--tasks`` empty chunks, for docs/scaling.md; and the cluster start and kernel warm-up.
"""

from __future__ import annotations

import argparse
import os
import pickle
import platform
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import ftarm
from ftarm import atlas
from ftarm.audit import WorkspaceTask, audit_workspace, workspace_chunk
from ftarm.executor import DaskExecutor, EmbeddedExecutor, Executor, plan_chunks
from ftarm.portable import PortableArm


def _nothing(_: None, task: int) -> int:
    return task


def timed(func: Callable[[], Any]) -> tuple[float, Any]:
    t0 = time.perf_counter()
    value = func()
    return time.perf_counter() - t0, value


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=4_000_000)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--atlas", default="panda,ur5,xarm7,kinova,planar_4r,spatial_4r")
    parser.add_argument("--tasks", type=int, default=2000)
    args = parser.parse_args()
    arm = ftarm.load_arm("panda")
    names = args.atlas.split(",")
    chunks = len(plan_chunks(args.samples, 16_384))
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}, ftarm {ftarm.__version__}; "
        f"load average {os.getloadavg()[0]:.1f}",
        flush=True,
    )

    setups: dict[str, Executor] = {"embedded": EmbeddedExecutor()}
    for workers in (1, 2):
        start, ex = timed(lambda w=workers: DaskExecutor.local(w))
        warm, seconds = timed(ex.warm_up)
        print(
            f"--workers {workers}: cluster up in {start:.1f} s; kernels loaded in "
            f"{max(seconds.values()):.1f} s (warm-up call {warm:.1f} s)",
            flush=True,
        )
        setups[f"--workers {workers}"] = ex

    audit_time: dict[str, float] = {k: float("inf") for k in setups}
    audit_compute: dict[str, float] = {}
    atlas_time: dict[str, float] = {k: float("inf") for k in setups}
    atlas_compute: dict[str, float] = {}
    reference: Any = None
    rows_ref: Any = None
    try:
        for ex in setups.values():  # load every kernel and the optimiser once, untimed
            audit_workspace(arm, 50_000, executor=ex)
            atlas.atlas_rows(names[:1], executor=ex)
        for r in range(args.rounds):
            for label, ex in setups.items():
                t, result = timed(lambda ex=ex: audit_workspace(arm, args.samples, executor=ex))
                if reference is None:
                    reference = result
                assert np.array_equal(result.worst_case, reference.worst_case), label
                assert result.to_dict() == reference.to_dict(), label
                if t < audit_time[label]:
                    audit_time[label] = t
                    assert ex.last_run is not None
                    audit_compute[label] = ex.last_run.compute_seconds
                t2, rows = timed(lambda ex=ex: atlas.atlas_rows(names, executor=ex))
                if rows_ref is None:
                    rows_ref = rows
                assert rows == rows_ref, label
                if t2 < atlas_time[label]:
                    atlas_time[label] = t2
                    assert ex.last_run is not None
                    atlas_compute[label] = ex.last_run.compute_seconds
                print(f"round {r + 1} {label}: audit {t:.2f} s, atlas {t2:.2f} s", flush=True)

        shipped = PortableArm.of(arm)
        part = workspace_chunk(shipped, WorkspaceTask(plan_chunks(16_384, 16_384)[0], 0, 1, 10_000))
        result_bytes = len(pickle.dumps(part))
        arm_bytes = len(pickle.dumps(shipped))
        task_bytes = len(pickle.dumps(WorkspaceTask(plan_chunks(16_384, 16_384)[0], 0, 1, 10_000)))
        two = setups["--workers 2"]
        assert isinstance(two, DaskExecutor)
        empty, _ = timed(
            lambda: two.run(_nothing, None, list(range(args.tasks)), lambda i, r: None)
        )
    finally:
        for ex in setups.values():
            ex.close()

    rows_n = len(rows_ref)
    print()
    print(
        "| sweep | where | wall time [s] | speed-up vs embedded | compute per chunk [ms] | "
        "overhead per chunk [ms] |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    audit_label = f"audit, {args.samples:,} Panda poses ({chunks} chunks)"
    atlas_label = f"atlas, {len(names)} arms ({rows_n} chunks)"
    for sweep, times, compute, n in (
        (audit_label, audit_time, audit_compute, chunks),
        (atlas_label, atlas_time, atlas_compute, rows_n),
    ):
        for label, t in times.items():
            workers = 1 if label == "embedded" else int(label.split()[-1])
            per = 1e3 * compute[label] / n
            over = 1e3 * (t * workers - compute[label]) / n
            speed = times["embedded"] / t
            print(f"| {sweep} | {label} | {t:.2f} | {speed:.2f}x | {per:.1f} | {over:.1f} |")
    print()
    print(
        f"scheduler: {args.tasks} empty chunks on 2 workers in {empty:.2f} s = "
        f"{1e3 * empty / args.tasks:.2f} ms per chunk ({args.tasks / empty:.0f} chunks/s)"
    )
    print(
        f"data per audit chunk of 16,384 poses: task {task_bytes} B, result {result_bytes} B "
        f"({result_bytes / 16_384:.1f} B/pose); the arm, once per run: {arm_bytes} B"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
