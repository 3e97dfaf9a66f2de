"""Scale-out benchmark: the same sweeps embedded, on 1 and on 2 local Dask workers.

Run: python scripts/bench/bench_scale.py [--samples 4000000] [--rounds 2] [--atlas ARMS]
     [--tasks 2000] [--map-region 0.2:0.6,-0.2:0.2,0.2:0.5] [--map-cell 0.05] [--map-samples 262144]
     [--targets 384] [--skip-audit] [--skip-atlas] [--skip-map] [--skip-reach] [--volume N]

In one process, side by side and interleaved (best of ``--rounds`` for each):
- the workspace audit of the Panda (``--samples`` poses, chunks of 16,384);
- the atlas of a few registry arms (one chunk per arm and task);
- the Panda's position-task map of a block (``--map-region`` in cubes of ``--map-cell``, no
  collisions, no limit margins, ``--map-samples`` Sobol poses): its sampling stage (chunks
  of 65,536 poses), its climb (chunks of 2,048 cells) and its refinement (chunks of 32
  cells: the first pass and the restart passes);
- reach over that map: the first ``--targets`` reachable cells of the embedded map, the map's
  poses as first guesses, every joint locked on the default grid of angles over its limits
  (chunks of 32 targets);
embedded (this process, the kernels on every core), with ``--workers 1`` and ``--workers 2``
(a LocalCluster on 127.0.0.1, ``cores // workers`` kernel threads each). Every run's answer
is checked to be bit for bit the embedded one. It reports the wall time, the speed-up, the
compute time per chunk inside the workers, and the overhead per chunk (worker time not spent
computing: scheduling, transfer, merge, idle). For docs/scaling.md, per stage: the CPU time
per chunk and per item of the embedded run (this process, all threads: less sensitive to the
machine's load than the wall time) and the data per chunk, the pickled task sent and result
returned, with the shared argument (the arm and the settings) sent once per run. Then the
scheduler's own cost per task, from ``--tasks`` empty chunks; and the cluster start and
kernel warm-up. With ``--volume N``, first (no cluster): the box around the Panda's reach and
the cubes of 4, 2 and 1 cm that ``N`` Sobol poses within the joint limits put the tip in, the
size of a whole-reach map for docs/scaling.md.
"""

from __future__ import annotations

import argparse
import os
import pickle
import platform
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

import ftarm
from ftarm.audit import atlas
from ftarm.audit.audit import audit_workspace
from ftarm.cell.constraints import UNCONSTRAINED
from ftarm.exceptions import InvalidInputError
from ftarm.executor import DaskExecutor, EmbeddedExecutor, Executor, RunStats, plan_chunks
from ftarm.failure.reach import ReachSettings, reach_targets
from ftarm.workmap import fault_tolerance_map

#: The map's block: 8 x 8 x 6 cubes of 5 cm in front of the Panda, all of them reachable.
MAP_REGION = "0.2:0.6,-0.2:0.2,0.2:0.5"

#: The map's own comparison fields (``seconds`` aside, every key of ``to_dict`` too).
MAP_ARRAYS = ("reachable", "q", "value", "worst_case", "index", "critical", "converged")


def _nothing(_: None, task: int) -> int:
    return task


def timed(func: Callable[[], Any]) -> tuple[float, Any]:
    t0 = time.perf_counter()
    value = func()
    return time.perf_counter() - t0, value


def items(task: Any) -> int:
    """What one chunk's task covers: poses, cells or targets (1 for an atlas row)."""
    chunk = getattr(task, "chunk", task)
    if hasattr(chunk, "cells"):
        return len(chunk.cells)
    if hasattr(chunk, "start") and hasattr(chunk, "stop"):
        return int(chunk.stop - chunk.start)
    return 1


def pickled(value: Any) -> int:
    """Bytes of ``value`` pickled (what Dask sends for plain Python objects and arrays)."""
    return len(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))


@dataclass
class Stage:
    """One or more runs of the same chunk function within a sweep, summed.

    Attributes:
        name: The chunk function.
        runs: Runs of it (the map's refinement: the first pass and each restart pass).
        chunks: Chunks over the runs.
        items: Poses, cells or targets over the chunks.
        seconds: Wall time of the runs [s].
        compute: Time inside the chunk function, summed over chunks [s].
        cpu: CPU time of this process during the runs, all threads [s].
        by_worker: Chunks per worker.
        task_bytes: Pickled tasks, summed (0 until measured).
        result_bytes: Pickled results, summed (0 until measured).
        shared_bytes: The pickled shared argument of one run (0 until measured).
    """

    name: str
    runs: int = 0
    chunks: int = 0
    items: int = 0
    seconds: float = 0.0
    compute: float = 0.0
    cpu: float = 0.0
    by_worker: Counter[str] = field(default_factory=Counter)
    task_bytes: int = 0
    result_bytes: int = 0
    shared_bytes: int = 0

    def add(self, stats: RunStats, cpu: float, covered: int) -> None:
        """Count one more run of the function."""
        self.runs += 1
        self.chunks += stats.chunks
        self.items += covered
        self.seconds += stats.seconds
        self.compute += stats.compute_seconds
        self.cpu += cpu
        self.by_worker.update(stats.by_worker)


class Recorder(Executor):
    """Runs the chunks through another executor and records every run, per chunk function.

    With ``keep`` set, it also keeps the tasks, the results and the shared argument of the
    runs, so that :meth:`measure_data` can pickle them after the timed sweep.
    """

    def __init__(self, inner: Executor) -> None:
        super().__init__()
        self.inner = inner
        self.kind = inner.kind
        self.in_process = inner.in_process
        self.stages: dict[str, Stage] = {}
        self.keep = False
        self._kept: list[tuple[str, Any, Sequence[Any], list[Any]]] = []

    @property
    def workers(self) -> int:
        """The inner executor's workers."""
        return self.inner.workers

    def start(self, *, keep: bool = False) -> None:
        """Forget the runs so far (a new sweep begins)."""
        self.stages = {}
        self.keep = keep
        self._kept = []

    def run(
        self,
        func: Callable[[Any, Any], Any],
        shared: Any,
        tasks: Sequence[Any],
        merge: Callable[[int, Any], None],
        *,
        describe: Callable[[Any], str] = str,
        progress: Callable[[int], None] | None = None,
    ) -> None:
        """Run through the inner executor; record the run's statistics."""
        results: list[Any] = []

        def kept(i: int, result: Any) -> None:
            if self.keep:
                results.append(result)
            merge(i, result)

        cpu = time.process_time()
        self.inner.run(func, shared, tasks, kept, describe=describe, progress=progress)
        cpu = time.process_time() - cpu
        stats = self.inner.last_run
        assert stats is not None
        self.last_run = stats
        name = func.__name__
        self.stages.setdefault(name, Stage(name)).add(stats, cpu, sum(items(t) for t in tasks))
        if self.keep:
            self._kept.append((name, shared, list(tasks), results))

    def measure_data(self) -> dict[str, Stage]:
        """Pickle the kept tasks, results and shared arguments into the stages' byte counts."""
        for name, shared, tasks, results in self._kept:
            stage = self.stages[name]
            stage.task_bytes += sum(pickled(t) for t in tasks)
            stage.result_bytes += sum(pickled(r) for r in results)
            stage.shared_bytes = max(stage.shared_bytes, pickled(shared))
        self._kept = []
        self.keep = False
        return self.stages

    def close(self) -> None:
        """Close the inner executor."""
        self.inner.close()


def region_option(text: str) -> list[tuple[float, float]]:
    """``x0:x1,y0:y1,z0:z1`` [m] for argparse."""
    from ftarm.cli.map import parse_region

    try:
        pairs = parse_region(text)
    except InvalidInputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    assert pairs is not None
    return pairs


def same_map(a: Any, b: Any) -> bool:
    """Two maps equal bit for bit (their time aside)."""
    if not all(np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True) for k in MAP_ARRAYS):
        return False
    da, db = a.to_dict(), b.to_dict()
    da.pop("seconds"), db.pop("seconds")
    return bool(da == db)


def _same_optional(a: Any, b: Any) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return bool(np.array_equal(a, b, equal_nan=True))


def same_reach(a: Any, b: Any) -> bool:
    """Two reach results equal bit for bit, witnesses included."""
    if a.to_dict() != b.to_dict() or len(a.targets) != len(b.targets):
        return False
    for ta, tb in zip(a.targets, b.targets, strict=True):
        if not _same_optional(ta.witness, tb.witness) or len(ta.joints) != len(tb.joints):
            return False
        for ja, jb in zip(ta.joints, tb.joints, strict=True):
            for k in ("angles", "reachable", "witnesses"):
                if not np.array_equal(getattr(ja, k), getattr(jb, k), equal_nan=True):
                    return False
    return True


def whole_reach(arm: Any, samples: int, sizes: Sequence[float] = (0.04, 0.02, 0.01)) -> None:
    """Print the box around the tips of ``samples`` Sobol poses, and per cube size the cubes
    the tips land in (a lower bound on the reachable ones that rises with the samples)."""
    from ftarm.arm.sampling import SobolPoints
    from ftarm.workmap import default_region
    from ftarm.workmap.binning import _tip_poses

    lower, upper = arm.kin.lower, arm.kin.upper
    chunk = 1 << 16
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    seen: list[set[int]] = [set() for _ in sizes]
    for start in range(0, samples, chunk):
        Q = SobolPoints(arm.n, 0, start).draw(min(chunk, samples - start), lower, upper)
        P, _ = _tip_poses(arm, Q)
        lo, hi = np.minimum(lo, P.min(axis=0)), np.maximum(hi, P.max(axis=0))
        for size, cells in zip(sizes, seen, strict=True):
            k = np.floor(P / size).astype(np.int64) + (1 << 20)
            cells.update(np.unique((k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]).tolist())
    box = default_region(np.vstack([lo, hi]), min(sizes))
    edges = [b - a for a, b in box]
    in_box = int(np.prod([round(e / min(sizes)) for e in edges]))
    print(
        f"whole reach, {samples:,} Sobol poses: box {' x '.join(f'{e:.2f}' for e in edges)} m "
        f"= {in_box:,} cubes of {min(sizes) * 100:g} cm",
        flush=True,
    )
    for size, cells in zip(sizes, seen, strict=True):
        volume = len(cells) * size**3
        print(
            f"  cubes of {size * 100:g} cm the tip lands in: {len(cells):,} = {volume:.2f} m^3 "
            f"= {volume / min(sizes) ** 3:,.0f} cubes of {min(sizes) * 100:g} cm",
            flush=True,
        )


def load_average() -> str:
    one, five, fifteen = os.getloadavg()
    return f"{one:.1f} / {five:.1f} / {fifteen:.1f} (1 / 5 / 15 min)"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=4_000_000, help="Poses of the audit.")
    parser.add_argument("--rounds", type=int, default=2, help="Rounds; the best is kept.")
    parser.add_argument("--atlas", default="panda,ur5,xarm7,kinova,planar_4r,spatial_4r")
    parser.add_argument("--tasks", type=int, default=2000, help="Empty chunks (0: none).")
    parser.add_argument("--map-region", type=region_option, default=region_option(MAP_REGION))
    parser.add_argument("--map-cell", type=float, default=0.05, help="Cube side [m].")
    parser.add_argument("--map-samples", type=int, default=4 << 16, help="Map's Sobol poses.")
    parser.add_argument("--targets", type=int, default=384, help="Reach targets (map cells).")
    for sweep in ("audit", "atlas", "map", "reach"):
        parser.add_argument(f"--skip-{sweep}", action="store_true", help=f"No {sweep}.")
    parser.add_argument("--volume", type=int, default=0, help="Poses for the reach's size.")
    args = parser.parse_args()
    arm = ftarm.load_arm("panda")
    position = ftarm.load_arm("panda", task="position")
    names = args.atlas.split(",")
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}, ftarm {ftarm.__version__}; "
        f"load average {load_average()}",
        flush=True,
    )
    if args.volume > 0:
        whole_reach(position, args.volume)
    map_kwargs: dict[str, Any] = dict(
        region=args.map_region,
        cell_size=args.map_cell,
        constraints=UNCONSTRAINED,
        samples=args.map_samples,
    )
    sweeps: dict[str, Callable[[Executor], Any]] = {}
    if not args.skip_audit:
        sweeps["audit"] = lambda ex: audit_workspace(arm, args.samples, executor=ex)
    if not args.skip_atlas:
        sweeps["atlas"] = lambda ex: atlas.atlas_rows(names, executor=ex)
    if not args.skip_map:
        sweeps["map"] = lambda ex: fault_tolerance_map(position, executor=ex, **map_kwargs)
    reach_in: dict[str, Any] = {}
    if not args.skip_reach:
        sweeps["reach"] = lambda ex: reach_targets(
            position,
            reach_in["targets"],
            guesses=reach_in["guesses"],
            constraints=UNCONSTRAINED,
            executor=ex,
        )
    if not sweeps:
        return 0
    same: dict[str, Callable[[Any, Any], bool]] = {
        "audit": lambda a, b: bool(
            np.array_equal(a.worst_case, b.worst_case) and a.to_dict() == b.to_dict()
        ),
        "atlas": lambda a, b: bool(a == b),
        "map": same_map,
        "reach": same_reach,
    }

    setups: dict[str, Recorder] = {"embedded": Recorder(EmbeddedExecutor())}
    for workers in (1, 2):
        start, ex = timed(partial(DaskExecutor.local, workers))
        warm, seconds = timed(ex.warm_up)
        print(
            f"--workers {workers}: cluster up in {start:.1f} s; kernels loaded in "
            f"{max(seconds.values()):.1f} s (warm-up call {warm:.1f} s)",
            flush=True,
        )
        setups[f"--workers {workers}"] = Recorder(ex)

    best: dict[str, dict[str, float]] = {s: {k: float("inf") for k in setups} for s in sweeps}
    stages: dict[str, dict[str, dict[str, Stage]]] = {s: {} for s in sweeps}
    data: dict[str, dict[str, Stage]] = {}
    reference: dict[str, Any] = {}
    empty = 0.0
    try:
        tiny: dict[str, Any] = dict(region=[(0.35, 0.4), (0.0, 0.05), (0.3, 0.35)], samples=4096)
        for ex in setups.values():  # load every kernel and the optimiser once, untimed
            if "audit" in sweeps:
                audit_workspace(arm, 50_000, executor=ex)
            if "atlas" in sweeps:
                atlas.atlas_rows(names[:1], executor=ex)
            if "map" in sweeps or "reach" in sweeps:
                cell = fault_tolerance_map(position, constraints=UNCONSTRAINED, executor=ex, **tiny)
                small = ReachSettings(angles=2, bisections=0, starts=2)
                reach_targets(
                    position,
                    cell.grid.centres(),
                    settings=small,
                    constraints=UNCONSTRAINED,
                    executor=ex,
                )
        if "reach" in sweeps:  # the targets: the reachable cells of the embedded map
            t, work = timed(lambda: fault_tolerance_map(position, **map_kwargs))
            if "map" in sweeps:
                reference["map"] = work
            cells = np.flatnonzero(work.reachable)[: args.targets]
            reach_in["targets"] = work.grid.centres()[cells]
            reach_in["guesses"] = work.q[cells]
            print(
                f"map for the reach targets: {work.grid.count} cells, {work.reachable_count} "
                f"reachable, {t:.1f} s; {len(cells)} targets",
                flush=True,
            )
        for r in range(args.rounds):
            for label, ex in setups.items():
                line = []
                for sweep, func in sweeps.items():
                    measure = r == 0 and label == "--workers 1"
                    ex.start(keep=measure)
                    t, result = timed(partial(func, ex))
                    if sweep not in reference:
                        reference[sweep] = result
                    assert same[sweep](result, reference[sweep]), f"{sweep}, {label}"
                    if measure:
                        data[sweep] = ex.measure_data()
                    if t < best[sweep][label]:
                        best[sweep][label] = t
                        stages[sweep][label] = ex.stages
                    line.append(f"{sweep} {t:.2f} s")
                print(
                    f"round {r + 1} {label}: {', '.join(line)}; load {os.getloadavg()[0]:.1f}",
                    flush=True,
                )
        if args.tasks > 0:
            two = setups["--workers 2"].inner
            assert isinstance(two, DaskExecutor)
            empty, _ = timed(
                lambda: two.run(_nothing, None, list(range(args.tasks)), lambda i, r: None)
            )
    finally:
        for ex in setups.values():
            ex.close()

    print(f"\nload average at the end: {load_average()}")
    print(
        "\n| sweep | where | wall time [s] | speed-up vs embedded | chunks | "
        "compute per chunk [ms] | overhead per chunk [ms] |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for sweep in sweeps:
        rows = _rows(sweep, best[sweep], stages[sweep], args, reference)
        for title, times, stage_of in rows:
            for label, t in times.items():
                workers = 1 if label == "embedded" else int(label.split()[-1])
                chunks = sum(s.chunks for s in stage_of(label))
                compute = sum(s.compute for s in stage_of(label))
                per = 1e3 * compute / chunks
                over = 1e3 * (t * workers - compute) / chunks
                speed = times["embedded"] / t
                print(
                    f"| {title} | {label} | {t:.2f} | {speed:.2f}x | {chunks} | {per:.1f} | "
                    f"{over:.1f} |"
                )
    print("\nchunks per worker, --workers 2:")
    for sweep in sweeps:
        for stage in stages[sweep]["--workers 2"].values():
            counts = [n for _, n in sorted(stage.by_worker.items())]
            spread = " + ".join(str(n) for n in counts)
            print(f"  {sweep}, {stage.name}: {spread} chunks on {len(counts)} worker(s)")
    print(
        "\n| stage | chunks | items per chunk | embedded CPU per chunk [ms] | "
        "embedded CPU per item [ms] | task per chunk [B] | result per chunk [B] | "
        "shared, once per run [B] |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for sweep in sweeps:
        for name, stage in stages[sweep]["embedded"].items():
            sent = data[sweep][name]
            print(
                f"| {sweep}: {name} ({stage.runs} run{'s' if stage.runs > 1 else ''}) | "
                f"{stage.chunks} | {stage.items / stage.chunks:,.1f} | "
                f"{1e3 * stage.cpu / stage.chunks:.1f} | {1e3 * stage.cpu / stage.items:.3f} | "
                f"{sent.task_bytes / sent.chunks:,.0f} | {sent.result_bytes / sent.chunks:,.0f} | "
                f"{sent.shared_bytes:,} |"
            )
    if args.tasks > 0:
        print(
            f"\nscheduler: {args.tasks} empty chunks on 2 workers in {empty:.2f} s = "
            f"{1e3 * empty / args.tasks:.2f} ms per chunk ({args.tasks / empty:.0f} chunks/s)"
        )
    return 0


def _one_stage(stages: dict[str, dict[str, Stage]], name: str, label: str) -> list[Stage]:
    return [stages[label][name]]


Rows = list[tuple[str, dict[str, float], Callable[[str], list[Stage]]]]


def _rows(
    sweep: str,
    times: dict[str, float],
    stages: dict[str, dict[str, Stage]],
    args: argparse.Namespace,
    reference: dict[str, Any],
) -> Rows:
    """The table's rows of one sweep: the whole sweep, and for the map each stage."""

    def whole(label: str) -> list[Stage]:
        return list(stages[label].values())

    if sweep == "audit":
        chunks = len(plan_chunks(args.samples, 16_384))
        return [(f"audit, {args.samples:,} Panda poses ({chunks} chunks)", times, whole)]
    if sweep == "atlas":
        return [(f"atlas, {len(args.atlas.split(','))} arms", times, whole)]
    if sweep == "reach":
        n = len(reference["reach"].targets)
        return [(f"reach over the map, {n} targets", times, whole)]
    work = reference["map"]
    title = (
        f"map, {work.grid.count} cells of {args.map_cell * 100:g} cm, {args.map_samples:,} samples"
    )
    rows: Rows = [(title, times, whole)]
    stages_of_map = (
        ("sample_chunk", "sampling"),
        ("climb_chunk", "climb"),
        ("refine_chunk", "refinement"),
    )
    for name, what in stages_of_map:
        stage_times = {label: stages[label][name].seconds for label in times}
        rows.append((f"map: {what} stage", stage_times, partial(_one_stage, stages, name)))
    return rows


if __name__ == "__main__":
    sys.exit(main())
