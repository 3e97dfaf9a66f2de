"""``ftarm map``: where to put the work, a map of fault tolerance over the workspace."""

from __future__ import annotations

import csv
import json
import sys
import time
from typing import Any

import click

from ftarm._kernels import MAP
from ftarm.cli.caps import MAP_SAMPLES, capped
from ftarm.cli.failure_probability import checked_probabilities, failure_probability_option
from ftarm.cli.options import (
    CONTEXT,
    AliasOption,
    ObjectiveChoice,
    Placement,
    RobotRef,
    _progress,
    cell_notes,
    compile_kernels_once,
    constraint_options,
    echo_structure,
    emit_json,
    executor_options,
    joint_unit,
    load_robot,
    make_constraints,
    open_placement,
    physical_text,
    robot_options,
    start_compiling,
)
from ftarm.defaults import MAP_OBJECTIVES, NOT_CHECKED
from ftarm.exceptions import InvalidInputError


def parse_region(text: str | None) -> list[tuple[float, float]] | None:
    """``x0:x1,y0:y1,z0:z1`` [m] as three pairs (bounds checked by the library)."""
    from ftarm.workmap.grid import parse_region as parse

    return None if text is None else parse(text, dims=(3,))


def parse_orientation(text: str) -> tuple[float, float, float] | None:
    """``free`` or ``R,P,Y`` [rad]."""
    if text.strip().lower() == "free":
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3:
        raise InvalidInputError(
            f"--orientation must be 'free' or three numbers roll,pitch,yaw [rad], got {text!r}"
        )
    return (values[0], values[1], values[2])


def map_options(func: Any) -> Any:
    """The options of the map itself."""
    from ftarm.defaults import (
        DEFAULT_CELL_SIZE,
        DEFAULT_MAX_CELLS,
        DEFAULT_MAX_SUBSETS,
        DEFAULT_POLISH_CELLS,
        DEFAULT_THRESHOLD,
        DEFAULT_TOLERANCE,
    )

    options = [
        click.option(
            "--region",
            metavar="X0:X1,Y0:Y1,Z0:Z1",
            help="The box to map [m], base frame (default: the box around every tip position "
            "of sampled poses).",
        ),
        click.option(
            "--cube-size",
            "--cell-size",
            "cell_size",
            cls=AliasOption,
            default=DEFAULT_CELL_SIZE,
            show_default=True,
            type=float,
            help="Side of the cubes [m], tiling the region from its lower corner.",
        ),
        click.option(
            "--orientation",
            default="free",
            show_default=True,
            help="Tool orientation: free, or roll,pitch,yaw [rad] held within --tolerance.",
        ),
        click.option(
            "--tolerance",
            default=DEFAULT_TOLERANCE,
            show_default=True,
            type=float,
            help="Largest angle [rad] from the held --orientation.",
        ),
        click.option(
            "--failures", default=1, show_default=True, type=int, help="Joints locked at once (k)."
        ),
        click.option(
            "--objective",
            default="worst-case",
            show_default=True,
            type=ObjectiveChoice(MAP_OBJECTIVES),
            help="Maximise, in each cell, the minimum over failures of the locked dexterity "
            "(worst-case), of the same over sigma_1 (index), of the tool speed left, m/s "
            "(velocity-capacity), of the dexterity left by a free-swinging joint "
            "(free-swinging), or of the tool speed left by a joint slowed to ALPHA of its "
            "limit (slowed:ALPHA), as optimize --objective.",
        ),
        click.option(
            "--threshold",
            default=DEFAULT_THRESHOLD,
            show_default=True,
            type=float,
            help="A cell whose value is above this counts as good (share reported), in the "
            "objective's unit.",
        ),
        click.option(
            "--samples",
            type=int,
            help="Poses of the sampling stage (default: about 48 landing in each cell).",
        ),
        click.option(
            "--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Sobol seed."
        ),
        click.option(
            "--polish",
            "polish_cells",
            default=DEFAULT_POLISH_CELLS,
            show_default=True,
            type=int,
            help="Cells the local search (SLSQP) polishes after the climb: all of a map with "
            "no more cells, else the best ones (more: slower, a hair better).",
        ),
        click.option(
            "--max-cells",
            default=DEFAULT_MAX_CELLS,
            show_default=True,
            type=int,
            help="Refuse regions with more cells than this.",
        ),
        click.option(
            "--max-subsets",
            default=DEFAULT_MAX_SUBSETS,
            show_default=True,
            type=int,
            help="Refuse more than this many locked subsets C(n, k) per pose.",
        ),
    ]
    for option in reversed(options):
        func = option(func)
    return func


@click.command("map", context_settings=CONTEXT)
@robot_options
@map_options
@capped(MAP_SAMPLES)
@constraint_options
@executor_options
@click.option(
    "--out",
    required=True,
    type=click.Path(file_okay=False),
    help="Folder for ROBOT_map.csv, ROBOT_map.png and ROBOT_map.json (the arm's identity: tip, "
    "tool, task, length, cell file; show --map checks it).",
)
@failure_probability_option(
    "Probability that JOINT fails during the task (repeatable): then reach's sweep at the "
    "centre of every reached cube adds P(complete) per cube (one failure survivable, the lock "
    "angle uniform over the joint's limits; slower: a reach run over the map)."
)
@click.option("--force", is_flag=True, help="Replace existing output files.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def map_cmd(
    ref: RobotRef,
    region: str | None,
    cell_size: float,
    orientation: str,
    tolerance: float,
    failures: int,
    objective: str,
    threshold: float,
    samples: int | None,
    seed: int,
    polish_cells: int,
    max_cells: int,
    max_subsets: int,
    cell_file: str | None,
    no_cell: bool,
    srdf: str | None,
    clearance: float,
    limit_margin: float | None,
    no_collisions: bool,
    placement: Placement,
    out: str,
    failure_probability: tuple[str, ...],
    force: bool,
    as_json: bool,
) -> None:
    """Map where ROBOT's tip keeps the most dexterity after its worst joint failure.

    Cubes of --cube-size tile the region. For each cube: whether a usable pose (within the
    limit margins and, unless --no-collisions, --clearance clear of the arm and its cell)
    puts the tip in it, and the best value of the objective over every such pose (the whole
    self-motion, every tool orientation unless --orientation holds one), with that pose and
    its critical joint. Sampled poses binned by cell; every cell's best pose climbs by
    batched random steps; then the pose search's local stage polishes the --polish best
    cells with the tip kept inside the cube. Writes ROBOT_map.csv, ROBOT_map.png and
    ROBOT_map.json, the arm's identity (tip, tool, task, length, cell file) that show --map
    checks.
    """
    from ftarm.io.files import atomic_open, check_writable, prepare_folder
    from ftarm.workmap import check_map_inputs, check_orientation, check_region

    pairs = check_region(parse_region(region))
    rpy = check_orientation(parse_orientation(orientation))
    check_map_inputs(objective, cell_size, tolerance, threshold, samples, polish_cells)
    start_compiling(MAP)  # while the arm and its cell load
    constraints = make_constraints(cell_file, no_cell, srdf, clearance, limit_margin, no_collisions)
    arm = load_robot(ref)
    from ftarm.cell.constraints import resolve
    from ftarm.measures.locked import locked_subsets
    from ftarm.workmap import Grid

    locked_subsets(arm.m, arm.n, failures, max_subsets)
    probabilities = checked_probabilities(failure_probability, arm.joint_names)
    if pairs is not None:
        Grid.over(pairs, cell_size, max_cells=max_cells)
    resolve(arm, constraints)  # a bad SRDF, cell or margin fails before anything is written
    folder = prepare_folder(out)
    csv_path = check_writable(folder / f"{arm.name}_map.csv", force=force)
    png_path = check_writable(folder / f"{arm.name}_map.png", force=force)
    json_path = check_writable(folder / f"{arm.name}_map.json", force=force)
    compile_kernels_once(MAP)
    with open_placement(placement) as executor:
        result = _run_map(
            executor,
            arm,
            region=pairs,
            cell_size=cell_size,
            orientation=rpy,
            tolerance=tolerance,
            failures=failures,
            objective=objective,
            constraints=constraints,
            samples=samples,
            seed=seed,
            threshold=threshold,
            max_cells=max_cells,
            max_subsets=max_subsets,
            polish_cells=polish_cells,
        )
        completion = None
        if probabilities is not None and not result.empty:
            completion = _completion(executor, arm, result, probabilities, constraints)
    if result.empty:
        raise InvalidInputError(
            f"{arm.name} reaches none of the {result.grid.count} cells of the region "
            f"{_region_text(result.grid.region())} with usable poses (tried {result.samples} "
            "samples); the map is empty and nothing was written: give a region within reach"
        )
    text = _csv_text(result, completion)
    with atomic_open(csv_path, "w", force=force) as handle:
        handle.write(text)
    from ftarm.workmap.identity import map_identity

    identity = map_identity(arm, cell_file, result.grid.size, text)
    with atomic_open(json_path, "w", force=force) as handle:
        json.dump(identity, handle, indent=1)
        handle.write("\n")
    from ftarm.workmap.figures import map_figure

    try:
        map_figure(result, png_path, force=force)
    except BaseException:
        csv_path.unlink(missing_ok=True)  # all the files or none
        json_path.unlink(missing_ok=True)
        raise
    payload = result.to_dict()
    payload["best"]["worst_case_physical"] = arm.task.physical(payload["best"]["worst_case"])
    payload["csv"] = str(csv_path)
    payload["figure"] = str(png_path)
    payload["identity"] = str(json_path)
    if completion is not None:
        payload["completion"] = completion_summary(arm, completion[1], completion[2])
    if as_json:
        emit_json(payload)
        return
    for line in summary_lines(payload, [joint_unit(arm, j) for j in range(arm.n)]):
        click.echo(line)
    echo_structure(result.structure)
    click.echo(f"wrote {csv_path}, {png_path} and {json_path} (the arm's identity)")


def _csv_text(result: Any, completion: Any) -> str:
    """The map's CSV: its header and rows, with ``probability`` when ``completion``."""
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    header, rows = result.csv_header(), result.csv_rows()
    if completion is not None:
        header.append("probability")
        for row, value in zip(rows, completion[0], strict=True):
            row.append("" if value != value else repr(float(value)))  # NaN: not reached
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def _completion(
    executor: Any, arm: Any, result: Any, p: tuple[float, ...], constraints: Any
) -> Any:
    """P(complete) per cube by reach's sweep over the reached cubes' centres."""
    from ftarm.failure.completion import map_completion

    count = result.reachable_count
    with _progress(count, f"{arm.name}: reach after a lock at {count} cube centres") as bar:
        return map_completion(
            arm, result, p, constraints=constraints, executor=executor, progress=bar.update
        )


def completion_summary(arm: Any, done: Any, reach: Any) -> dict[str, Any]:
    """``completion`` of ``map --json``: P(complete) over the reached cubes and the sweep behind
    it (its effort, verdicts and witness check)."""
    values = done.values
    s = reach.to_dict()
    return {
        "failure_probability": dict(zip(arm.joint_names, done.failure_probability, strict=True)),
        "target": "the centre of each cube the map reached",
        "cubes": len(values),
        "mean": done.mean,
        "min": float(values.min()) if len(values) else None,
        "reachable_cubes": s["reachable_count"],
        "tolerant_cubes": s["tolerant_count"],
        "search_cubes": done.search_targets,
        "resolution": done.resolution,
        "lock_ranges": "each joint's limits",
        "search": s["search"],
        "angles": s["angles"],
        "bisections": s["bisections"],
        "witness_check": s["witness_check"],
    }


def _values(q: list[float], units: list[str]) -> str:
    """``[0.1000, 0.2000] rad``, or each value with its unit when they differ."""
    if len(set(units)) == 1:
        return "[" + ", ".join(f"{v:.4f}" for v in q) + f"] {units[0]}"
    return "[" + ", ".join(f"{v:.4f} {u}" for v, u in zip(q, units, strict=True)) + "]"


def _region_text(region: list[list[float]]) -> str:
    return ",".join(f"{lo:g}:{hi:g}" for lo, hi in region)


def _run_map(executor: Any, arm: Any, **options: Any) -> Any:
    """``fault_tolerance_map(arm, **options)`` on ``executor``, with a progress bar a stage."""
    from ftarm.workmap import fault_tolerance_map

    bars: dict[str, Any] = {}
    began = {"samples": time.perf_counter()}
    labels = {
        "samples": f"{arm.name}: sampling poses",
        "climb": f"{arm.name}: climbing in every cell",
        "cells": f"{arm.name}: polishing cells",
        "restarts": f"{arm.name}: restarting cells from neighbours",
    }

    def announce(cubes: int, samples: int) -> None:
        if sys.stderr.isatty():  # off a terminal, stderr keeps to the one line of an error
            click.echo(
                f"{arm.name}: map of {cubes:,} cubes x {samples:,} samples, then a climb in "
                "every reached cube; the bars estimate each stage from its first chunk",
                err=True,
            )
        began["samples"] = time.perf_counter()

    def progress(stage: str, done: int, total: int) -> None:
        if stage not in bars:
            bar = _progress(max(total, 1), labels[stage], began.get(stage))
            bar.__enter__()
            bars[stage] = [bar, 0]
        bar, seen = bars[stage]
        bar.update(done - seen)
        bars[stage][1] = done
        if done >= total:
            bar.__exit__(None, None, None)

    try:
        return fault_tolerance_map(
            arm,
            **options,
            executor=executor,
            progress=progress,
            announce=announce,
        )
    finally:
        for bar, _seen in bars.values():
            bar.__exit__(None, None, None)


def summary_lines(payload: dict[str, Any], units: list[str] | None = None) -> list[str]:
    """The text output of ``ftarm map`` from its JSON payload (``units``: each joint's, for
    the best pose; default rad)."""
    p = payload
    held = (
        "any tool orientation"
        if p["orientation"] is None
        else f"tool at rpy {p['orientation']} within {p['orientation_tolerance']:g} rad"
    )
    lines = [
        f"{p['robot']}: {p['objective']} map, task {p['task']} (m = {p['m']}), n = {p['n']}, "
        f"{p['failures']} failure(s), {held}",
        f"region {_region_text(p['region'])} m in {p['cells']} cubes of {p['cell_size']:g} m "
        f"({' x '.join(str(s) for s in p['shape'])})",
        f"reachable: {_cubes(p['reachable_cells'])} ({100 * p['reachable_share']:.1f} %); the "
        f"search (SLSQP or the climb) converged in {p['converged_cells']}",
    ]
    unreached = p["unreached"]["cells"]
    if unreached:
        lines.append(
            f"not reached: {_cubes(unreached)}, a search verdict (no usable pose among "
            f"{p['samples']} samples, the climb and the polish): "
            f"{'it' if unreached == 1 else 'they'} may still be reachable; more --samples search "
            "harder, and reach --region tests the centres"
        )
    b = p["best"]
    x, y, z = b["centre"]
    lines.append(
        f"best cell: centre ({x:.3f}, {y:.3f}, {z:.3f}) m, {p['objective']} {b['value']:.4f}"
        f"{'' if p['unit'] == 'unitless' else ' ' + p['unit']} "
        f"(worst case {b['worst_case']:.4f}, index {b['index']:.4f}, efficiency "
        f"{b['efficiency']:.3f}), critical {b['critical_joint']}"
    )
    if "worst_case_physical" in b:
        phys = physical_text(b["worst_case_physical"], p["length"])
        lines.append(f"  worst case {b['worst_case']:.4f} ({phys})")
    lines.append("  its pose q = " + _values(b["q"], units or ["rad"] * len(b["q"])))
    v = p["value"]
    lines.append(
        "over the reachable cells: "
        + ", ".join(f"{k} {v[k]:.4f}" for k in ("p0", "p5", "p25", "p50", "p75", "p95", "p100"))
        + (f"; ideal {p['ideal']:.4f}" if p["unit"] == "unitless" else f" {p['unit']}")
    )
    lines.append(
        f"{100 * p['above_threshold']:.1f} % of the reachable cells above {p['threshold']:g}"
    )
    c = p["constraints"]
    if c["collisions"] == NOT_CHECKED:
        pass  # said by cell_notes below
    elif c["collisions"]:
        lines.append(
            f"poses {c['clearance'] * 1e3:g} mm clear of the arm and its cell, within the limit "
            "margins"
        )
    else:
        lines.append("collisions were not constraints (--no-collisions)")
    lines.extend(cell_notes(c))
    lines.append(f"{p['samples']} samples, {p['seconds']:.1f} s")
    if "completion" in p:
        lines.extend(_completion_lines(p["completion"]))
    return lines


def _cubes(count: int) -> str:
    """``1 cube``, ``2 cubes``."""
    return f"{count} cube" if count == 1 else f"{count} cubes"


def _completion_lines(c: dict[str, Any]) -> list[str]:
    given = ", ".join(f"{j} {v:g}" for j, v in c["failure_probability"].items() if v > 0)
    mean = "-" if c["mean"] is None else f"{c['mean']:.4f}"
    return [
        f"P(complete) at the centres of the {c['cubes']} reached cubes: mean {mean}, min "
        f"{c['min']:.4f} (failure probabilities: {given or 'none'}; one failure survivable, "
        "the lock angle uniform over the joint's limits)",
        f"  by reach's sweep: {c['reachable_cubes']} centres reached, {c['tolerant_cubes']} "
        f"failure tolerant; {c['search_cubes']} values count a search verdict (no start "
        f"reached: {c['search']['starts']} starts, {c['angles']} angles, {c['bisections']} "
        "bisections): lower bounds",
    ]
