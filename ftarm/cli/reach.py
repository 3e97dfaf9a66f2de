"""``ftarm reach``: which targets the arm can still reach with a joint locked at any angle."""

from __future__ import annotations

import contextlib
from typing import Any

import click

from ftarm._kernels import IK
from ftarm.cli.caps import ANGLES, BISECTIONS, STARTS, capped
from ftarm.cli.failure_probability import checked_probabilities, failure_probability_option
from ftarm.cli.options import (
    CONTEXT,
    AliasOption,
    Placement,
    RobotRef,
    _floats,
    _progress,
    cell_notes,
    compile_kernels_once,
    constraint_options,
    emit_json,
    executor_options,
    joint_unit,
    load_robot,
    make_constraints,
    open_placement,
    robot_options,
    start_compiling,
)
from ftarm.defaults import DEFAULT_REACH_STARTS
from ftarm.io.report import format_table

#: Named tasks a targets header, a region or a map selects when --task is not given.
_NAMED = {"x,y": "planar", "x,y,z": "position", "x,y,z,wx,wy,wz": "pose"}


def lock_range_option(func: Any) -> Any:
    """--lock-range JOINT=LO:HI (repeatable), handed over as ``lock_range`` (a tuple)."""
    return click.option(
        "--lock-range",
        "lock_range",
        multiple=True,
        metavar="JOINT=LO:HI",
        help="The angles [rad or m] at which JOINT may lock, narrower than its limits "
        "(repeatable; default: the limits).",
    )(func)


def parse_lock_ranges(values: tuple[str, ...]) -> dict[str, tuple[float, float]]:
    """``("joint4=-2.5:-1", ...)`` as ``{"joint4": (-2.5, -1.0)}``."""
    out: dict[str, tuple[float, float]] = {}
    for value in values:
        name, sep, rest = value.partition("=")
        lo, colon, hi = rest.partition(":")
        try:
            if not sep or not colon or not name.strip():
                raise ValueError
            pair = (float(lo), float(hi))
        except ValueError:
            raise click.BadParameter(
                f"expected JOINT=LO:HI (numbers in rad or m), got {value!r}",
                param_hint="'--lock-range'",
            ) from None
        if name.strip() in out:
            raise click.BadParameter(f"{name.strip()} is given twice", param_hint="'--lock-range'")
        out[name.strip()] = pair
    return out


def _task_of(arm: Any, ref: RobotRef, rows: str | None, what: str) -> Any:
    """The arm in the task the targets name (when --task is not given)."""
    if ref.task is not None or rows is None:
        return arm
    return arm.with_task(_NAMED.get(rows, rows))


def _check_columns(arm: Any, header_rows: str | None, path: str) -> None:
    from ftarm.arm.ik import goal_columns
    from ftarm.arm.tasks import resolve_task

    if header_rows is None:
        raise click.UsageError(
            f"the targets file {path} names no x, y or z column; its header names the task's "
            f"rows: {', '.join(goal_columns(arm.task))}"
        )
    named = goal_columns(resolve_task(header_rows, arm.length))
    need = goal_columns(arm.task)
    if named != need:
        raise click.UsageError(
            f"the targets file {path} has columns for {', '.join(named)}, but task "
            f"{arm.task.name} needs {', '.join(need)}"
        )


@click.command("reach", context_settings=CONTEXT)
@robot_options
@click.option(
    "--targets",
    "targets_path",
    type=click.Path(dir_okay=False),
    help="Targets CSV: a header naming the task's rows (x,y | x,y,z | x,y,z,roll,pitch,yaw "
    "[m, rad]), one target a line.",
)
@click.option(
    "--map",
    "map_path",
    type=click.Path(dir_okay=False),
    help="A map CSV of ftarm map (x,y,z cell centres, ..., one column per joint): its cells "
    "are the targets, its poses the first guesses.",
)
@click.option(
    "--region",
    help="Targets on a grid: x0:x1,y0:y1[,z0:z1] [m], cells tiling it from its lower corner.",
)
@click.option(
    "--cube-size",
    "--cell-size",
    "cell_size",
    cls=AliasOption,
    default=0.05,
    show_default=True,
    type=float,
    help="Side of a --region cube (square in 2-D) [m]; the targets are their centres.",
)
@click.option(
    "--orientation",
    help="roll,pitch,yaw [rad] of every --region or --map target (a pose task).",
)
@lock_range_option
@click.option(
    "--healthy-in-lock-ranges",
    "healthy_in_ranges",
    is_flag=True,
    help="Count a target reachable only when the healthy arm reaches it with every joint "
    "inside its lock range (the artificial limits of ftarm limits).",
)
@click.option(
    "--angles",
    default=12,
    show_default=True,
    type=int,
    help="Lock angles per joint, evenly spaced over its lock range (ends included).",
)
@click.option(
    "--bisections",
    default=5,
    show_default=True,
    type=int,
    help="Bisections of each pair of neighbouring angles whose verdicts differ.",
)
@click.option(
    "--starts",
    default=DEFAULT_REACH_STARTS,
    show_default=True,
    type=int,
    help="Sobol starts of inverse kinematics at a grid angle before a target is called "
    "unreachable (at most 16 at a bisection midpoint).",
)
@capped(ANGLES, BISECTIONS, STARTS)
@click.option(
    "--tolerance",
    default=1e-4,
    show_default=True,
    type=float,
    help="Largest tip position error of a reached target [m].",
)
@click.option(
    "--orientation-tolerance",
    default=1e-3,
    show_default=True,
    type=float,
    help="Largest tip orientation error of a reached target [rad] (pose tasks).",
)
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(min=0),
    help="Seed of the Sobol starts.",
)
@click.option(
    "--max-cells",
    default=20_000,
    show_default=True,
    type=int,
    help="Refuse a region of more cells, or a targets file of more rows, than this.",
)
@constraint_options
@failure_probability_option(
    "Probability that JOINT fails during the task (repeatable): reports P(complete) per "
    "target, one failure survivable, the lock angle uniform over its lock range."
)
@click.option(
    "--out", type=click.Path(file_okay=False), help="Folder for the CSVs, the figure and JSON."
)
@click.option("--force", is_flag=True, help="Replace existing output files.")
@executor_options
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def reach_cmd(
    ref: RobotRef,
    targets_path: str | None,
    map_path: str | None,
    region: str | None,
    cell_size: float,
    orientation: str | None,
    lock_range: tuple[str, ...],
    healthy_in_ranges: bool,
    angles: int,
    bisections: int,
    starts: int,
    tolerance: float,
    orientation_tolerance: float,
    seed: int,
    max_cells: int,
    cell_file: str | None,
    no_cell: bool,
    srdf: str | None,
    clearance: float,
    limit_margin: float | None,
    no_collisions: bool,
    failure_probability: tuple[str, ...],
    out: str | None,
    force: bool,
    placement: Placement,
    as_json: bool,
) -> None:
    """Which targets ROBOT still reaches when one joint locks, at any angle of its lock range.

    For every target, every joint and every lock angle on a grid over the joint's lock range
    (refined by bisection where reachability changes), batched inverse kinematics asks whether
    the other joints, within their limit margins and (unless --no-collisions) --clearance
    clear of the arm itself and its cell, put the tip on the target. A target is failure
    tolerant when every joint locked at every angle still reaches it. Every 'reachable' has a
    witness pose checked by forward kinematics; 'unreachable' and 'stranded' are 'search'
    verdicts (no start reached it: --starts, 100 iterations each, at --angles refined by
    --bisections) unless a distance bound 'certified' them.
    """
    from ftarm.failure.reach import ReachSettings, reach_targets

    given = [x for x in (targets_path, map_path, region) if x is not None]
    if len(given) != 1:
        raise click.UsageError("give the targets with one of --targets, --map or --region")
    if orientation is not None and targets_path is not None:
        raise click.UsageError("--orientation goes with --region or --map (a targets file has it)")
    if force and out is None:
        raise click.UsageError("--force goes with --out")
    lock = parse_lock_ranges(lock_range)
    start_compiling(IK)  # while the arm, its cell and the targets load
    constraints = make_constraints(cell_file, no_cell, srdf, clearance, limit_margin, no_collisions)
    arm = load_robot(ref)
    ik = _ik_settings(tolerance, orientation_tolerance)
    settings = ReachSettings(angles=angles, bisections=bisections, starts=starts, seed=seed, ik=ik)
    arm, targets, guesses, grid, source = _targets(
        arm, ref, targets_path, map_path, region, cell_size, orientation, max_cells
    )
    if targets_path is not None and len(targets) > max_cells:
        raise click.UsageError(
            f"the targets file {targets_path} has {len(targets)} targets, over the cap of "
            f"{max_cells}; raise --max-cells or give fewer targets"
        )
    from ftarm.cell.constraints import resolve
    from ftarm.failure.reach import lock_ranges

    lock_ranges(arm, lock)  # refuse bad ranges, margins, cells before any output or work
    resolve(arm, constraints)
    probabilities = checked_probabilities(failure_probability, arm.joint_names)
    paths = _output_paths(arm, out, force)
    compile_kernels_once(IK)
    with contextlib.ExitStack() as stack:
        executor = stack.enter_context(open_placement(placement))
        bar = stack.enter_context(_progress(len(targets), f"{arm.name}: {len(targets)} targets"))
        result = reach_targets(
            arm,
            targets,
            lock=lock,
            settings=settings,
            guesses=guesses,
            constraints=constraints,
            grid=grid,
            source=source,
            executor=executor,
            progress=bar.update,
            healthy_in_ranges=healthy_in_ranges,
        )
    note = executor.summary()
    if note is not None:
        click.echo(note, err=True)
    payload = result.to_dict()
    done = _add_probabilities(result, payload, probabilities)
    if paths is not None:
        payload.update(_write(result, payload, None if done is None else done.values, paths, force))
    if as_json:
        emit_json(payload)
        return
    _print(result, payload, {n: joint_unit(arm, j) for j, n in enumerate(arm.joint_names)})


def _add_probabilities(result: Any, payload: dict[str, Any], p: tuple[float, ...] | None) -> Any:
    """``failure_probability``, ``probability`` (the mean), ``probability_search_targets``,
    ``probability_resolution`` and ``targets[].probability``: P(complete | target), and the
    :class:`~ftarm.failure.completion.ReachCompletion` (``None`` without probabilities)."""
    if p is None:
        return None
    from ftarm.failure.completion import reach_completion

    done = reach_completion(result, p)
    payload["failure_probability"] = dict(zip(result.info["joint_names"], p, strict=True))
    payload["probability"] = done.mean
    payload["probability_search_targets"] = done.search_targets
    payload["probability_resolution"] = done.resolution
    for target, value in zip(payload["targets"], done.values, strict=True):
        target["probability"] = float(value)
    return done


def _ik_settings(tolerance: float, orientation_tolerance: float) -> Any:
    from ftarm.arm.ik import IKSettings

    return IKSettings(
        position_tolerance=tolerance, orientation_tolerance=orientation_tolerance, wrap=True
    )


def _targets(
    arm: Any,
    ref: RobotRef,
    targets_path: str | None,
    map_path: str | None,
    region: str | None,
    cell_size: float,
    orientation: str | None,
    max_cells: int,
) -> tuple[Any, Any, Any, Any, str]:
    """The arm in the targets' task, the targets, first guesses, the grid and the source."""
    import numpy as np

    from ftarm.arm.ik import goal_columns
    from ftarm.failure.targets import header_task, read_targets
    from ftarm.io.csv_table import read_csv_table

    if targets_path is not None:
        header = read_csv_table(targets_path, "targets file").header
        rows = header_task(header)
        arm = _task_of(arm, ref, rows, "targets file")
        _check_columns(arm, rows, targets_path)
        values, _ = read_targets(targets_path, goal_columns(arm.task))
        return arm, values, None, None, "file"
    rpy = _orientation(orientation)
    if region is not None:
        arm, centres, grid = _region_targets(arm, ref, region, cell_size, rpy, max_cells)
        guesses, source = None, "region"
    else:
        from ftarm.workmap import read_map_csv

        assert map_path is not None
        arm = _task_of(arm, ref, "x,y,z" + (",wx,wy,wz" if rpy else ""), "map")
        from ftarm.workmap.grid import Grid

        cells = read_map_csv(map_path, arm.joint_names)
        _note_map_arm(map_path, arm)
        grid = Grid.of_centres(cells.centres, cells.cell_size)  # the map's cubes: volumes
        if grid.count != len(cells.centres) or not np.allclose(grid.centres(), cells.centres):
            grid = None  # rows that are not a whole grid in order: no volumes
        centres, guesses, source = cells.centres, cells.q, "map"
    columns = goal_columns(arm.task)
    if any(c in ("roll", "pitch", "yaw") for c in columns) and rpy is None:
        raise click.UsageError(
            f"task {arm.task.name} needs an orientation for every target; give --orientation "
            "R,P,Y or a position task (--task position)"
        )
    values = centres if rpy is None else np.hstack([centres, np.tile(rpy, (len(centres), 1))])
    return arm, values, guesses, grid, source


def _note_map_arm(map_path: str, arm: Any) -> None:
    """A note when the map was made for another tip, tool, task or length: reach takes only
    its cubes as targets (and its poses as starts), so the map stays legal input."""
    from ftarm.arm.identity import identity_mismatch
    from ftarm.workmap.identity import read_identity

    identity, _ = read_identity(map_path)
    differs = None if identity is None else identity_mismatch(identity, arm)
    if differs is not None:
        click.echo(
            f"ftarm: note: the map {map_path} was made for another arm ({differs}); reach takes "
            "only its cubes as targets, for this arm",
            err=True,
        )


def _orientation(orientation: str | None) -> Any:
    """The roll, pitch, yaw of --orientation [rad], or ``None``."""
    if orientation is None:
        return None
    rpy = _floats(orientation, "--orientation")
    if len(rpy) != 3:
        raise click.BadParameter(
            f"give three numbers roll,pitch,yaw [rad], got {orientation!r}",
            param_hint="'--orientation'",
        )
    return rpy


def _region_targets(
    arm: Any, ref: RobotRef, region: str, cell_size: float, rpy: Any, max_cells: int
) -> tuple[Any, Any, Any]:
    """The arm in the region's task, the centres of its cells and its grid."""
    from ftarm.arm.ik import goal_columns
    from ftarm.workmap.grid import Grid, parse_region

    pairs = parse_region(region)
    lower = [lo for lo, _ in pairs]
    dims = "x,y" if len(lower) == 2 else "x,y,z"
    if rpy is not None and len(lower) == 2:
        raise click.UsageError("--orientation needs a 3-D region x0:x1,y0:y1,z0:z1")
    arm = _task_of(arm, ref, dims + (",wx,wy,wz" if rpy else ""), "region")
    linear = [c for c in goal_columns(arm.task) if c in ("x", "y", "z")]
    if linear != dims.split(","):
        raise click.UsageError(
            f"a {len(lower)}-D region gives targets {dims}, but task {arm.task.name} needs "
            f"{', '.join(goal_columns(arm.task))}"
        )
    grid = Grid.over(pairs, cell_size, max_cells=max_cells)
    return arm, grid.centres(), grid


def _output_paths(arm: Any, out: str | None, force: bool) -> dict[str, Any] | None:
    """The output files, checked before any work."""
    if out is None:
        return None
    from ftarm.io.files import output_paths

    names = {
        "csv": f"{arm.name}_reach.csv",
        "witnesses": f"{arm.name}_reach_witnesses.csv",
        "figure": f"{arm.name}_reach.png",
        "file": f"{arm.name}_reach.json",
    }
    return dict(output_paths(out, names, force=force))


def _write(
    result: Any, payload: dict[str, Any], probability: Any, paths: dict[str, Any], force: bool
) -> dict[str, str]:
    from ftarm.failure.figures import reach_figure
    from ftarm.failure.tables import reach_csv, witness_csv
    from ftarm.io.files import atomic_write, dumps

    atomic_write(paths["csv"], reach_csv(result, probability), force=force)
    atomic_write(paths["witnesses"], witness_csv(result), force=force)
    reach_figure(result, paths["figure"], force=force)
    files = {k: str(v) for k, v in paths.items()}
    atomic_write(paths["file"], dumps({**payload, **files}) + "\n", force=force)
    return files


def _print(result: Any, payload: dict[str, Any], units: dict[str, str]) -> None:
    """The text of ``ftarm reach`` (``units``: each arm joint's, rad or m)."""
    info = result.info
    count, reach = payload["count"], payload["reachable_count"]
    click.echo(
        f"{info['robot']}: {count} targets ({result.source}), task {info['task']} "
        f"({', '.join(result.columns)}), n = {len(info['joint_names'])}"
    )
    share = payload["tolerant_share"]
    inside = " (every joint inside its lock range)" if result.healthy_in_ranges else ""
    line = f"reachable when healthy{inside}: {reach}; failure tolerant: {payload['tolerant_count']}"
    if share is not None:
        line += f" ({100 * share:.1f} % of the reachable)"
    click.echo(line)
    if "tolerant_volume" in payload:
        click.echo(
            f"volume: reachable {payload['reachable_volume']:.4g}, failure tolerant "
            f"{payload['tolerant_volume']:.4g} (m^{len(result.grid.shape)})"
        )
    rows = []
    for r, j in zip(result.ranges, payload["joints"], strict=True):
        frac = j["stranded_share"]
        rows.append(
            [
                r.name,
                f"{r.lower:.4f}:{r.upper:.4f} {units[r.name]}"
                + (" (narrowed)" if r.narrowed else ""),
                j["stranded_targets"],
                "-" if frac is None else f"{100 * frac:.1f} %",
                f"{100 * j['stranded_angle_share']:.1f} %",
            ]
        )
    click.echo("")
    click.echo(
        format_table(
            ["joint", "lock range", "strands", "of reachable", "mean share of range"], rows
        )
    )
    click.echo(f"\nstrands most: {payload['strands_most'] or 'none'}")
    if "probability" in payload:
        for line in probability_lines(payload):
            click.echo(line)
    if count <= 20:
        click.echo("")
        click.echo(_target_table(result, payload, units))
    s, w = payload["search"], payload["witness_check"]
    click.echo(
        f"\nsearch: {s['starts']} Sobol starts after the warm starts, at most {s['iterations']} "
        f"iterations each; {s['ik_runs']} runs; {s['unreachable_verdicts']} unreachable verdicts "
        f"(tolerance {payload['tolerance']['position']:g} m)"
    )
    v = s["verdicts"]
    click.echo(
        f"verdicts: {v['search']} stranding intervals or unreachable targets are search verdicts "
        f"({s['starts']} starts, {payload['angles']} angles, {payload['bisections']} "
        f"bisections: they may still be reachable), {v['certified']} certified by a distance "
        "bound"
    )
    click.echo(
        f"witnesses: {w['witnesses']} checked by Pinocchio's forward kinematics, largest tip "
        f"error {w['position_error']:.2g} m" + ("" if w["ok"] else " (NOT within the tolerance)")
    )
    for line in cell_notes(payload["constraints"]):
        click.echo(line)
    if "csv" in payload:
        click.echo(
            f"wrote {payload['csv']}, {payload['witnesses']}, {payload['figure']}, "
            f"{payload['file']}"
        )


def probability_lines(payload: dict[str, Any]) -> list[str]:
    """The text of P(complete) from a payload with ``probability``: the mean, the failure
    probabilities, and how many values count a search verdict (lower bounds)."""
    given = ", ".join(f"{j} {v:g}" for j, v in payload["failure_probability"].items() if v > 0)
    mean = payload["probability"]
    return [
        f"mean P(complete): {'-' if mean is None else f'{mean:.4f}'} (one failure survivable, "
        f"lock angle uniform over the lock range; failure probabilities: {given or 'none'})",
        f"  {payload['probability_search_targets']} of the targets' P(complete) count a search "
        "verdict (a stranding interval or an unreachable target no start reached): lower bounds; "
        f"the interval ends move a value by at most {payload['probability_resolution']:.2g}",
    ]


def _target_table(result: Any, payload: dict[str, Any], units: dict[str, str]) -> str:
    names = result.info["joint_names"]
    rows = []
    for t, shown in zip(result.targets, payload["targets"], strict=True):
        stranded = "; ".join(
            f"{names[j.joint]} "
            + " ".join(
                f"[{a:.3f}, {b:.3f}] {units[names[j.joint]]} {v}"
                for (a, b), v in zip(j.intervals, j.verdicts, strict=True)
            )
            for j in t.stranded_by
        )
        rows.append(
            [
                ", ".join(f"{v:.4g}" for v in t.target),
                "yes" if t.reachable else "no",
                "yes" if t.tolerant else "no",
                stranded or ("-" if t.reachable else f"(not reachable: {t.verdict})"),
            ]
            + ([f"{shown['probability']:.4f}"] if "probability" in shown else [])
        )
    header = ["target", "reachable", "tolerant", "stranded by (lock angles)"]
    return format_table(header + (["P(complete)"] if "probability" in payload else []), rows)
