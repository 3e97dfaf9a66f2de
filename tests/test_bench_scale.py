"""The small helpers of scripts/bench/bench_scale.py: what a chunk covers, and the recording
executor
whose per-stage counts and byte sizes go into docs/benchmarks.md and docs/scaling.md."""

from __future__ import annotations

import argparse
import importlib.util
import pickle
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ftarm.audit.audit import WorkspaceTask
from ftarm.executor import Chunk, EmbeddedExecutor, plan_chunks
from ftarm.workmap import RefineTask, SampleTask

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "bench" / "bench_scale.py"


@pytest.fixture(scope="module")
def bench() -> Any:
    spec = importlib.util.spec_from_file_location("bench_scale", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_scale"] = module
    spec.loader.exec_module(module)
    return module


def test_items_counts_poses_cells_and_targets(bench) -> None:
    chunk = plan_chunks(100, 30)[3]
    assert bench.items(chunk) == 10  # the reach plan: targets 90-99
    assert bench.items(WorkspaceTask(plan_chunks(50_000, 16_384)[1], 0, 1, 10)) == 16_384
    assert bench.items(SampleTask(2, 131_072, 140_000)) == 140_000 - 131_072
    q = np.zeros((5, 3, 7))
    assert bench.items(RefineTask(0, np.arange(5), q, np.zeros((5, 3)), q)) == 5
    assert bench.items("an atlas row") == 1


def _times(shared: int, task: Any) -> int:
    return shared * (task.size if isinstance(task, Chunk) else task)


def test_the_recorder_passes_results_in_order_and_sums_runs_per_function(bench) -> None:
    rec = bench.Recorder(EmbeddedExecutor())
    assert rec.in_process and rec.kind == "embedded"
    rec.start(keep=True)
    seen: list[tuple[int, int]] = []
    rec.run(_times, 2, plan_chunks(7, 3), lambda i, r: seen.append((i, r)))
    rec.run(_times, 3, [1, 2, 3, 4], lambda i, r: seen.append((i, r)))
    assert seen == [(0, 6), (1, 6), (2, 2), (0, 3), (1, 6), (2, 9), (3, 12)]
    stages = rec.measure_data()
    assert list(stages) == ["_times"]
    stage = stages["_times"]
    assert (stage.runs, stage.chunks, stage.items) == (2, 7, 7 + 4)
    assert stage.by_worker == {"embedded": 7}
    assert stage.seconds >= stage.compute > 0 and stage.cpu >= 0
    tasks = [*plan_chunks(7, 3), 1, 2, 3, 4]
    assert stage.task_bytes == sum(_pickled(t) for t in tasks)
    assert stage.result_bytes == sum(_pickled(r) for _, r in seen)
    assert stage.shared_bytes == max(_pickled(2), _pickled(3))
    rec.start()  # a new sweep: the counts start again, and nothing is kept
    rec.run(_times, 1, [5], lambda i, r: None)
    assert rec.stages["_times"].chunks == 1 and rec.measure_data()["_times"].task_bytes == 0


def _pickled(value: object) -> int:
    return len(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))


def test_a_bad_region_is_an_argparse_error(bench) -> None:
    assert bench.region_option("0:1,2:3,4:5") == [(0.0, 1.0), (2.0, 3.0), (4.0, 5.0)]
    with pytest.raises(argparse.ArgumentTypeError, match="x0:x1,y0:y1,z0:z1"):
        bench.region_option("0:1,2:3")
