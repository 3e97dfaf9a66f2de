"""Benchmark of the workspace map (the README's numbers), side by side in one run.

Run: python scripts/bench/bench_map.py [--workers N] [--skip-whole] [--skip-plain] [--skip-climb]
                                 [--climb-cost]

1. The Panda's position-task map at 5 cm cells over its whole reach (the default region:
   the box around the tip positions of sampled poses), ``--no-collisions --limit-margin 0``:
   cells, reachable cells, seconds (bar: <= 120 s), wall and CPU time of each stage.
2. Against the plain way on the same cells, in one run: one ``optimize_pose(arm,
   target=cell centre)`` (default effort, no collisions, no margins) per cell of a 3 x 3 x 3
   block of 5 cm cells, against ``fault_tolerance_map`` of the same block. Bar: at least 20
   times faster at an equal or better median value. The map runs twice (best time kept),
   before and after the plain runs.
3. What the polish adds to the climb: the done-when block (``0.3:0.6,-0.15:0.15,0.2:0.5``,
   216 cells of 5 cm) mapped with the climb alone (``polish_cells=0``) and with every cell
   polished (the default for a map this small): the gap per cell and the times.
4. With ``--climb-cost`` (for docs/scaling.md): the climb's cost per cube and its bytes, from
   one chunk in four of the whole-reach map's climb, each timed on its own in this process.

The machine is shared: CPU seconds (``time.process_time``, all threads) are reported beside
wall seconds, and the ratios are what the bars are about.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import ftarm
from ftarm.cell.constraints import UNCONSTRAINED
from ftarm.search.optimize import optimize_pose
from ftarm.workmap import fault_tolerance_map

#: The block of the side-by-side comparison: 3 x 3 x 3 cells of 5 cm in front of the Panda.
BLOCK = [(0.35, 0.5), (-0.075, 0.075), (0.3, 0.45)]

#: The issue's done-when block: 6 x 6 x 6 cells of 5 cm.
DONE_WHEN = [(0.3, 0.6), (-0.15, 0.15), (0.2, 0.5)]


def _timed(func, *args, **kwargs):  # type: ignore[no-untyped-def]
    wall, cpu = time.perf_counter(), time.process_time()
    out = func(*args, **kwargs)
    return out, time.perf_counter() - wall, time.process_time() - cpu


def _stages() -> tuple[dict[str, float], dict[str, int], object]:
    marks: dict[str, float] = {}
    totals: dict[str, int] = {}
    t0 = time.perf_counter()

    def progress(stage: str, done: int, total: int) -> None:
        marks.setdefault(stage, time.perf_counter() - t0)
        totals[stage] = max(totals.get(stage, 0), total)

    return marks, totals, progress


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, help="Run the map's chunks on N local workers.")
    parser.add_argument("--skip-whole", action="store_true", help="Skip the whole-reach map.")
    parser.add_argument("--skip-plain", action="store_true", help="Skip the plain-way runs.")
    parser.add_argument(
        "--skip-climb", action="store_true", help="Skip the climb-against-polish comparison."
    )
    parser.add_argument(
        "--climb-cost", action="store_true", help="Time one climb chunk in four of the map."
    )
    args = parser.parse_args()
    arm = ftarm.load_arm("panda", task="position")
    ok = True
    executor = None
    if args.workers:
        from ftarm.executor import open_executor

        executor = open_executor(args.workers)
    fault_tolerance_map(arm, region=BLOCK, constraints=UNCONSTRAINED, samples=4096)  # warm up

    if not args.skip_whole:
        marks, totals, progress = _stages()
        whole, wall, cpu = _timed(
            fault_tolerance_map,
            arm,
            cell_size=0.05,
            constraints=UNCONSTRAINED,
            executor=executor,
            progress=progress,
        )
        d = whole.to_dict()
        stages = ", ".join(f"{k} ({totals[k]}) from {v:.1f} s" for k, v in marks.items())
        print(
            f"1. panda position map, 5 cm, whole reach {d['region']}: {d['cells']} cells, "
            f"{d['reachable_cells']} reachable ({d['converged_cells']} converged), "
            f"{d['samples']} samples\n   {wall:.1f} s wall, {cpu:.1f} s CPU in this process "
            f"({stages}); best {d['best']['value']:.4f} at {np.round(d['best']['centre'], 3)}; "
            f"median {d['value']['p50']:.4f}  (bar: <= 120 s) {'PASS' if wall <= 120 else 'FAIL'}"
        )
        ok &= wall <= 120

    if not args.skip_plain:
        block, t_map, c_map = _timed(
            fault_tolerance_map, arm, region=BLOCK, constraints=UNCONSTRAINED, executor=executor
        )
        centres = block.grid.centres()
        plain_values = []
        t_plain = c_plain = 0.0
        for centre in centres:
            result, wall, cpu = _timed(optimize_pose, arm, target=centre, constraints=UNCONSTRAINED)
            plain_values.append(result.value)
            t_plain += wall
            c_plain += cpu
        again, t_map2, c_map2 = _timed(
            fault_tolerance_map, arm, region=BLOCK, constraints=UNCONSTRAINED, executor=executor
        )
        assert np.array_equal(again.value, block.value, equal_nan=True)  # deterministic
        t_map, c_map = min(t_map, t_map2), min(c_map, c_map2)
        med_map = float(np.median(block.value[block.reachable]))
        med_plain = float(np.median(plain_values))
        speed = t_plain / t_map
        below = int(np.sum(block.value < np.array(plain_values) - 1e-9))
        passed = speed >= 20 and med_map >= med_plain - 1e-12
        print(
            f"2. the same {block.grid.count} cells (5 cm, block {BLOCK}):\n"
            f"   map: {t_map:.2f} s wall ({c_map:.2f} s CPU), median {med_map:.6f}, "
            f"{block.reachable_count} reachable\n"
            f"   one optimize_pose(target=centre) per cell: {t_plain:.1f} s wall ({c_plain:.1f} s "
            f"CPU), median {med_plain:.6f}\n"
            f"   the map is {speed:.1f}x faster (CPU {c_plain / c_map:.1f}x) at a median "
            f"{100 * (med_map / med_plain - 1):+.3f} %; cells below the plain value: {below}  "
            f"(bar: >= 20x at an equal or better median) {'PASS' if passed else 'FAIL'}"
        )
        ok &= passed
    if not args.skip_climb:
        climbed, t_climb, _ = _timed(
            fault_tolerance_map,
            arm,
            region=DONE_WHEN,
            constraints=UNCONSTRAINED,
            polish_cells=0,
            executor=executor,
        )
        polished, t_polish, _ = _timed(
            fault_tolerance_map, arm, region=DONE_WHEN, constraints=UNCONSTRAINED, executor=executor
        )
        r = polished.reachable & climbed.reachable
        gap = 100 * (polished.value[r] - climbed.value[r]) / polished.value[r]
        print(
            f"3. the done-when block, {polished.grid.count} cells ({int(np.sum(r))} reachable): "
            f"climb alone {t_climb:.2f} s, median {np.median(climbed.value[r]):.6f}; climb and "
            f"polish {t_polish:.2f} s, median {np.median(polished.value[r]):.6f}\n"
            f"   polish over climb per cell: median {np.median(gap):+.3f} %, largest "
            f"{np.max(gap):+.3f} %; cells the polish left unchanged: {int(np.sum(gap == 0))}; "
            f"within 0.1 %: {int(np.sum(gap <= 0.1))}"
        )
    if args.climb_cost:
        _climb_cost(arm)
    if executor is not None:
        executor.close()
    return 0 if ok else 1


def _climb_cost(arm: ftarm.Arm) -> None:
    """Time one climb chunk in four of the whole-reach map, each alone, with its bytes."""
    import pickle

    import ftarm.workmap as workmap
    from ftarm.workmap.climb import CLIMB_CHUNK, ClimbTask, climb_chunk

    caught: dict[str, object] = {}

    class _Stop(Exception):
        pass

    def catch(executor, setup, best, cells, climbs, progress):  # type: ignore[no-untyped-def]
        caught.update(setup=setup, best=best, cells=cells)
        raise _Stop

    real = workmap._climb
    workmap._climb = catch
    try:
        fault_tolerance_map(arm, cell_size=0.05, constraints=UNCONSTRAINED)
    except _Stop:
        pass
    finally:
        workmap._climb = real
    setup, best, cells = caught["setup"], caught["best"], caught["cells"]
    cpu = wall = 0.0
    cubes = task_bytes = result_bytes = timed = 0
    plan = range(0, len(cells), CLIMB_CHUNK)  # type: ignore[arg-type]
    for i, a in enumerate(plan):
        if i % 4:
            continue
        chunk = np.array(cells[a : a + CLIMB_CHUNK], dtype=np.int64)  # type: ignore[index]
        task = ClimbTask(i, chunk, best.q[chunk], best.scores[chunk])  # type: ignore[attr-defined]
        part, w, c = _timed(climb_chunk, setup, task)
        cpu, wall, cubes, timed = cpu + c, wall + w, cubes + len(chunk), timed + 1
        task_bytes += len(pickle.dumps(task))
        result_bytes += len(pickle.dumps(part))
    print(
        f"4. the climb of the whole reach: {timed} of its {len(plan)} chunks, {cubes} cubes: "
        f"{1e3 * cpu / cubes:.2f} ms CPU per cube ({1e3 * wall / cubes:.2f} ms wall), "
        f"{cpu / cubes * CLIMB_CHUNK:.2f} s CPU per chunk of {CLIMB_CHUNK}; task "
        f"{task_bytes / cubes:.0f} B per cube, result {result_bytes / cubes:.0f} B per cube"
    )


if __name__ == "__main__":
    raise SystemExit(main())
