"""``ftarm plan``: a motion along a tip path that keeps the worst case high, and its failures."""

from __future__ import annotations

from typing import Any

import click

from ftarm._kernels import BATCH, IK
from ftarm.cli.caps import FAILURE_TIMES, WAYPOINTS, capped
from ftarm.cli.failure_probability import checked_probabilities, failure_probability_option
from ftarm.cli.options import (
    CONTEXT,
    RobotRef,
    _floats,
    cell_notes,
    compile_kernels_once,
    constraint_options,
    emit_json,
    load_robot,
    make_constraints,
    robot_options,
)
from ftarm.cli.reach import _NAMED
from ftarm.io.report import format_table

#: Effort of the pose search behind ``--start best``.
BEST_START_EFFORT = 1.0

#: Defaults of the recoverability planner's options (ftarm.failure.plan.PlanSettings's).
DEFAULT_LANES = 96
DEFAULT_LANE_SPACING = 0.1


def recoverability_options(func: Any) -> Any:
    """The options of the motion planned for recoverability (``--recoverability``)."""
    options = [
        click.option(
            "--recoverability",
            is_flag=True,
            help="Also plan a motion for recoverability: the self-motion, through lanes along "
            "the start's self-motion, that recovers from the most (joint, time) failures. "
            "Several times slower.",
        ),
        click.option(
            "--lanes",
            type=int,
            help=f"With --recoverability: most lanes besides the two motions [default: "
            f"{DEFAULT_LANES}].",
        ),
        click.option(
            "--lane-spacing",
            type=float,
            help=f"With --recoverability: distance between neighbouring lanes along the "
            f"start's self-motion [rad or m] [default: {DEFAULT_LANE_SPACING:g}].",
        ),
    ]
    for option in reversed(options):
        func = option(func)
    return func


def _lane_settings(
    recoverability: bool, lanes: int | None, spacing: float | None
) -> dict[str, Any]:
    """The PlanSettings keywords of the recoverability options (usage errors without it)."""
    given = [name for name, v in (("--lanes", lanes), ("--lane-spacing", spacing)) if v is not None]
    if given and not recoverability:
        verb = "goes" if len(given) == 1 else "go"
        raise click.UsageError(f"{' and '.join(given)} {verb} with --recoverability")
    return {
        "lanes": DEFAULT_LANES if lanes is None else lanes,
        "lane_spacing": DEFAULT_LANE_SPACING if spacing is None else spacing,
    }


def _point(text: str | None, option: str) -> Any:
    import numpy as np

    if text is None:
        return None
    values = _floats(text, option)
    if len(values) != 3 or not all(np.isfinite(values)):
        raise click.BadParameter(
            f"give three numbers x,y,z, all finite, got {text!r}", param_hint=f"'{option}'"
        )
    return np.array(values)


@click.command("plan", context_settings=CONTEXT)
@robot_options
@click.option(
    "--path",
    "path_spec",
    required=True,
    help="The tip path: a CSV (a header naming the task's rows, x,y,z[,roll,pitch,yaw] [m, "
    "rad], optionally time [s]; one waypoint a line), or circle or line.",
)
@click.option(
    "--size",
    default=0.1,
    show_default=True,
    type=float,
    help="circle: its radius; line: its length [m].",
)
@click.option(
    "--centre",
    help="circle: its centre; line: its midpoint, x,y,z [m] (default: the path starts at the "
    "start pose's tip).",
)
@click.option(
    "--plane",
    default="xy",
    show_default=True,
    type=click.Choice(["xy", "xz", "yz"]),
    help="The plane of a circle (world axes).",
)
@click.option(
    "--direction",
    default="1,0,0",
    show_default=True,
    help="The direction of a line, x,y,z.",
)
@click.option(
    "--waypoints",
    default=100,
    show_default=True,
    type=int,
    help="Waypoints of a circle or line.",
)
@click.option(
    "--duration",
    default=10.0,
    show_default=True,
    type=float,
    help="Duration of a circle or line, or of a CSV path without a time column [s].",
)
@click.option(
    "--start",
    default="best",
    show_default=True,
    help="The start pose: best (the most fault-tolerant pose on the path's first point, or "
    "anywhere for a circle or line without --centre), a named pose, or one value per joint "
    "[rad or m].",
)
@click.option(
    "--effort",
    default=BEST_START_EFFORT,
    show_default=True,
    type=float,
    help="Work of the pose search behind --start best (as ftarm optimize --effort).",
)
@click.option(
    "--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Seed of that search."
)
@click.option(
    "--step",
    default=0.05,
    show_default=True,
    type=float,
    help="Largest self-motion step of the planned motion per waypoint [rad or m].",
)
@click.option(
    "--failure-times",
    default=20,
    show_default=True,
    type=int,
    help="Failure times, evenly over the path: every joint fails at each.",
)
@click.option(
    "--recovery-tolerance",
    default=1e-3,
    show_default=True,
    type=float,
    help="Largest tip error [m] on the rest of the path of a recoverable failure.",
)
@click.option(
    "--recovery-orientation-tolerance",
    default=1e-2,
    show_default=True,
    type=float,
    help="The same for the tip orientation [rad] (tasks with angular rows).",
)
@capped(WAYPOINTS, FAILURE_TIMES)
@recoverability_options
@click.option(
    "--ik",
    default="ftarm",
    show_default=True,
    type=click.Choice(["ftarm", "pink"]),
    help="Who moves the arm: ftarm (gradient projection and damped least squares) or pink "
    '(ftarm.integrations.pink\'s fault-tolerance task, needs pip install "ftarm[pink]").',
)
@constraint_options
@failure_probability_option(
    "Probability that JOINT fails during the path (repeatable): reports each motion's "
    "probability of finishing, the failure time uniform over the path, one failure survivable."
)
@click.option(
    "--out", type=click.Path(file_okay=False), help="Folder for the CSVs, the figure and JSON."
)
@click.option("--force", is_flag=True, help="Replace existing output files.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def plan_cmd(
    ref: RobotRef,
    path_spec: str,
    size: float,
    centre: str | None,
    plane: str,
    direction: str,
    waypoints: int,
    duration: float,
    start: str,
    effort: float,
    seed: int,
    step: float,
    failure_times: int,
    recovery_tolerance: float,
    recovery_orientation_tolerance: float,
    recoverability: bool,
    lanes: int | None,
    lane_spacing: float | None,
    ik: str,
    cell_file: str | None,
    no_cell: bool,
    srdf: str | None,
    clearance: float,
    limit_margin: float | None,
    no_collisions: bool,
    failure_probability: tuple[str, ...],
    out: str | None,
    force: bool,
    as_json: bool,
) -> None:
    """A joint motion whose tip follows a path, with the self-motion chosen to keep the worst
    case high, against the minimum-norm motion from the same start; then every joint fails
    at every failure time and the others finish the path.

    The planned motion projects the gradient of the worst case into the null space of J at
    each waypoint (gradient projection with a line search); the minimum-norm motion goes
    straight to each waypoint. For both: the worst case along the path (min, mean), the
    tracking error, the limit margin and the share of (joint, time) failures the arm recovers
    from within --recovery-tolerance. With --recoverability, a third motion: the self-motion
    that recovers from the most of those failures (dynamic programming over lanes).
    """
    from ftarm.arm.ik import IKSettings
    from ftarm.failure.plan import PlanSettings, plan_motion

    if force and out is None:
        raise click.UsageError("--force goes with --out")

    if ik == "pink" and recoverability:
        raise click.UsageError("--recoverability plans ftarm's own motions: not with --ik pink")
    lane_settings = _lane_settings(recoverability, lanes, lane_spacing)
    constraints = make_constraints(cell_file, no_cell, srdf, clearance, limit_margin, no_collisions)
    settings = PlanSettings(
        step=step,
        failure_times=failure_times,
        recovery_tolerance=recovery_tolerance,
        recovery_orientation_tolerance=recovery_orientation_tolerance,
        ik=IKSettings(iterations=60),
        **lane_settings,
    )
    arm = load_robot(ref)
    probabilities = checked_probabilities(failure_probability, arm.joint_names)
    kind = path_spec.strip().lower()
    if kind in ("circle", "line") and not (size > 0 and size < float("inf")):
        raise click.BadParameter(
            f"must be a positive number of metres, got {size}", param_hint="--size"
        )
    file_path = None
    if kind not in ("circle", "line"):
        file_path = path_spec
        arm = _file_task(arm, ref, file_path)
    from ftarm.cell.constraints import resolve

    active = resolve(arm, constraints)  # bad margins or cells fail before any work
    _check_task(arm, ik)  # and a task the motions cannot follow, before the start's search
    centre_point = _point(centre, "--centre")
    paths = _output_paths(arm, out, force, recoverability)
    path, q0, label = _path_and_start(
        arm,
        kind,
        file_path,
        size,
        centre_point,
        plane,
        direction,
        waypoints,
        duration,
        start,
        effort,
        seed,
        constraints,
        active,
        settings,
    )
    given = click.get_current_context().get_parameter_source("failure_times")
    if given != click.core.ParameterSource.DEFAULT and failure_times > len(path.time) - 1:
        raise click.UsageError(
            f"--failure-times {failure_times} is more than the path's {len(path.time) - 1} "
            "intervals between waypoints (one failure time each at most); give at most "
            f"{len(path.time) - 1}, or more --waypoints"
        )
    compile_kernels_once((*BATCH, *IK))  # the measures, and the motions' inverse kinematics
    if ik == "pink":
        result = _pink_plan(arm, path, q0, settings, constraints, label)
    else:
        result = plan_motion(
            arm,
            path,
            q0,
            settings=settings,
            constraints=constraints,
            start=label,
            recoverability=recoverability,
        )
    payload = {**result.to_dict(), "ik": ik}
    _add_finish(result, payload, probabilities)
    if paths is not None:
        payload.update(_write(result, payload, paths, force))
    if as_json:
        emit_json(payload)
        return
    _print(result, payload)


def _check_task(arm: Any, ik: str) -> None:
    """A task whose goals a tip path cannot give (part of an orientation), or that pink's
    tracking cannot follow (not position or pose), refused before any work."""
    from ftarm.arm.ik import goal_columns

    goal_columns(arm.task)
    linear = sum(1 for i in arm.task.rows if i < 3)
    if ik == "pink" and (linear, len(arm.task.rows) - linear) not in ((3, 0), (3, 3)):
        raise click.UsageError(
            f"--ik pink follows a path in the position or pose task, not {arm.task.name!r}; "
            "give --task position or --task pose, or --ik ftarm"
        )


def _pink_plan(arm: Any, path: Any, q0: Any, settings: Any, constraints: Any, label: str) -> Any:
    """``--ik pink``: the same plan, its motions by pink (ftarm.integrations.plan)."""
    from ftarm.integrations.extras import MissingExtraError

    try:
        from ftarm.integrations.plan import plan_with_pink

        return plan_with_pink(
            arm, path, q0, settings=settings, constraints=constraints, start=label
        )
    except MissingExtraError as exc:
        raise click.UsageError(f"--ik pink: {exc}") from None


def _file_task(arm: Any, ref: RobotRef, file_path: str) -> Any:
    """The arm in the task a path file's header names (when --task is not given)."""
    from ftarm.arm.ik import goal_columns
    from ftarm.arm.tasks import resolve_task
    from ftarm.failure.targets import TIME_COLUMNS, header_task
    from ftarm.io.csv_table import read_csv_table

    header = read_csv_table(file_path, "path file").header
    rows = header_task([h for h in header if h.lower() not in TIME_COLUMNS])
    if rows is None:
        raise click.UsageError(
            f"the path file {file_path} names no x, y or z column; its header names the task's "
            f"rows: {', '.join(goal_columns(arm.task))}, and optionally time"
        )
    if ref.task is None:
        return arm.with_task(_NAMED.get(rows, rows))
    named = goal_columns(resolve_task(rows, arm.length))
    if named != goal_columns(arm.task):
        raise click.UsageError(
            f"the path file {file_path} has columns for {', '.join(named)}, but task "
            f"{arm.task.name} needs {', '.join(goal_columns(arm.task))}"
        )
    return arm


def _path_and_start(
    arm: Any,
    kind: str,
    file_path: str | None,
    size: float,
    centre: Any,
    plane: str,
    direction: str,
    waypoints: int,
    duration: float,
    start: str,
    effort: float,
    seed: int,
    constraints: Any,
    active: Any,
    settings: Any,
) -> tuple[Any, Any, str]:
    """The path and the start pose (a circle or line without a centre starts at its tip)."""
    import numpy as np
    import pinocchio as pin

    from ftarm.arm.ik import Goals, goal_columns
    from ftarm.failure.plan import TipPath, circle_path, line_direction, line_path
    from ftarm.failure.targets import read_targets

    dvec = _point(direction, "--direction")
    if kind == "line" and file_path is None:
        line_direction(dvec)  # refused before the start pose is searched for
    fixed: Any = None
    if file_path is not None:
        values, time = read_targets(file_path, goal_columns(arm.task), what="path file", time=True)
        if len(values) < 2:
            raise click.UsageError(f"the path file {file_path} needs at least 2 waypoints")
        if time is None:
            time = np.linspace(0.0, duration, len(values))
        fixed = TipPath(np.asarray(time), Goals.of(arm.task, values), "file")
        first = fixed.goals.values[0]
    elif centre is not None:
        first = _first_point(kind, centre, size, plane, dvec)
    else:
        first = None
    q0, label = _start(arm, start, first, effort, seed, constraints, active)
    if fixed is not None:
        return fixed, q0, label
    R, p = arm.tip_pose(q0)
    rpy = pin.rpy.matrixToRpy(R)
    if centre is None:
        axis = np.eye(3)[{"xy": 0, "xz": 0, "yz": 1}[plane]]
        centre = p - size * axis if kind == "circle" else p + 0.5 * size * line_direction(dvec)
    common = {"orientation": rpy, "waypoints": waypoints, "duration": duration}
    if kind == "circle":
        return circle_path(arm, centre, size, plane=plane, **common), q0, label
    return line_path(arm, centre, size, direction=dvec, **common), q0, label


def _first_point(kind: str, centre: Any, size: float, plane: str, dvec: Any) -> Any:
    """The first waypoint's position of a circle or line with a given centre."""
    import numpy as np

    if kind == "circle":
        a = {"xy": 0, "xz": 0, "yz": 1}[plane]
        return centre + size * np.eye(3)[a]
    from ftarm.failure.plan import line_direction

    return centre - 0.5 * size * line_direction(dvec)


def _start(
    arm: Any,
    start: str,
    first: Any,
    effort: float,
    seed: int,
    constraints: Any,
    active: Any,
) -> tuple[Any, str]:
    """The start pose of --start, and how it was chosen."""
    import numpy as np

    text = start.strip()
    if text.lower() != "best":
        if text in arm.poses:
            return arm.check_q(arm.pose(text)), f"pose {text!r}"
        try:
            values = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise click.BadParameter(
                f"give best, a pose name ({', '.join(sorted(arm.poses))}) or {arm.n} numbers, "
                f"got {start!r}",
                param_hint="'--start'",
            ) from None
        return arm.check_q(values), "given q"
    from ftarm.search.optimize import check_search, optimize_pose

    check_search(arm, effort=effort)
    compile_kernels_once()
    target = None
    if first is not None:
        linear = [i for i in arm.task.rows if i < 3]
        if len(linear) == 3:
            target = np.asarray(first, dtype=float)[:3] if len(first) != 6 else first
    result = optimize_pose(arm, effort=effort, seed=seed, target=target, constraints=constraints)
    click.echo(
        f"{arm.name}: start at its best pose (worst case {result.value:.4f}), found in "
        f"{result.seconds:.1f} s",
        err=True,
    )
    return result.q, "best"


def _output_paths(
    arm: Any, out: str | None, force: bool, recoverability: bool
) -> dict[str, Any] | None:
    if out is None:
        return None
    from ftarm.io.files import output_paths

    names = {
        "csv": f"{arm.name}_plan.csv",
        "minimum_norm_csv": f"{arm.name}_plan_minimum_norm.csv",
        "failures_csv": f"{arm.name}_plan_failures.csv",
        "figure": f"{arm.name}_plan.png",
        "file": f"{arm.name}_plan.json",
    }
    if recoverability:
        names["recoverability_csv"] = f"{arm.name}_plan_recoverability.csv"
    return dict(output_paths(out, names, force=force))


def _add_finish(result: Any, payload: dict[str, Any], p: tuple[float, ...] | None) -> None:
    """``failure_probability``, and per motion ``finish_probability`` and
    ``recovered_time_share`` (per joint), with ``--failure-probability``."""
    if p is None:
        return
    from ftarm.failure.completion import path_completion

    names = result.info["joint_names"]
    payload["failure_probability"] = dict(zip(names, p, strict=True))
    start, end = float(result.time[0]), float(result.time[-1])
    for key, motion in result.motions.items():
        if payload.get(key) is None:
            continue
        rec = motion.recovery
        done = path_completion(rec.recoverable, rec.times, start, end, p)
        payload[key]["finish_probability"] = done.probability
        payload[key]["recovered_time_share"] = dict(zip(names, done.shares, strict=True))


def _write(
    result: Any, payload: dict[str, Any], paths: dict[str, Any], force: bool
) -> dict[str, str]:
    from ftarm.failure.figures import recovery_figure
    from ftarm.failure.tables import recovery_csv, trajectory_csv
    from ftarm.io.files import atomic_write, dumps

    names = result.info["joint_names"]
    atomic_write(paths["csv"], trajectory_csv(result.time, result.planned.q, names), force=force)
    atomic_write(
        paths["minimum_norm_csv"],
        trajectory_csv(result.time, result.minimum_norm.q, names),
        force=force,
    )
    if result.recoverability is not None:
        atomic_write(
            paths["recoverability_csv"],
            trajectory_csv(result.time, result.recoverability.q, names),
            force=force,
        )
    atomic_write(paths["failures_csv"], recovery_csv(result), force=force)
    recovery_figure(result, paths["figure"], force=force)
    files = {k: str(v) for k, v in paths.items()}
    atomic_write(paths["file"], dumps({**payload, **files}) + "\n", force=force)
    return files


#: The motions of a plan's table, by JSON key.
_MOTION_LABELS = {
    "planned": "planned",
    "minimum_norm": "minimum norm",
    "recoverability": "recoverability",
}


def _print_motions(payload: dict[str, Any]) -> None:
    """The table of the motions, and a line when one of them is not clear."""
    rows = []
    for key, label in _MOTION_LABELS.items():
        m = payload[key]
        if m is None:
            continue
        rows.append(
            [
                label,
                f"{m['worst_case_min']:.4f}",
                f"{m['worst_case_mean']:.4f}",
                f"{1000 * m['tracking_error']:.3g} mm",
                f"{m['limit_margin']:.3f}",
                _clear_text(m["clear"]),
                f"{100 * m['recoverable_share']:.1f} %",
            ]
            + ([f"{m['finish_probability']:.4f}"] if "finish_probability" in m else [])
        )
    click.echo("")
    columns = ["motion", "worst case min", "mean", "tracking error", "limit margin", "clear"]
    columns += ["recoverable", *(["P(finish)"] if "failure_probability" in payload else [])]
    click.echo(format_table(columns, rows))
    clearance = payload["constraints"].get("clearance")
    if any(payload[key] is not None and payload[key]["clear"] is False for key in _MOTION_LABELS):
        click.echo(
            f"\nNOT clear: a motion comes closer than {1000 * float(clearance or 0):g} mm to "
            "contact on the convex hulls at some waypoint (the exact meshes may be farther: "
            "'ftarm audit --trajectory' on its CSV checks them)"
        )


def _print(result: Any, payload: dict[str, Any]) -> None:
    info, path = result.info, payload["path"]
    size = "" if path["size"] is None else f" of {path['size']:g} m"
    click.echo(
        f"{info['robot']}: {path['kind']}{size}, {path['waypoints']} waypoints over "
        f"{path['duration']:g} s, task {info['task']}; start: {result.start}"
    )
    _print_motions(payload)
    if payload.get("ik") == "pink":
        click.echo(
            "motions by pink: planned with ftarm's fault-tolerance task, minimum norm without it "
            "(ftarm.integrations.pink.follow_path); both measured, and their failures "
            "recovered, by ftarm"
        )
    tol = payload["recovery_tolerance"]["position"]
    click.echo(
        f"\nrecoverable: a joint locks at one of {payload['failure_times']} times and the others "
        f"finish the path within {1000 * tol:g} mm"
    )
    if "failure_probability" in payload:
        given = ", ".join(f"{j} {v:g}" for j, v in payload["failure_probability"].items() if v > 0)
        click.echo(
            f"P(finish): failure probabilities {given or 'none'}, one failure survivable, at a "
            "time uniform over the path, the joint locked where it is then; each failure time "
            "stands for the stretch of the path nearest it"
        )
    if payload["recoverability"] is not None:
        click.echo(_search_line(payload["recoverability"]))
    for line in cell_notes(payload["constraints"]):
        click.echo(line)
    if "csv" in payload:
        extra = payload.get("recoverability_csv")
        click.echo(
            f"wrote {payload['csv']}, {payload['minimum_norm_csv']}, "
            + (f"{extra}, " if extra else "")
            + f"{payload['failures_csv']}, {payload['figure']}, {payload['file']}"
        )


def _clear_text(clear: bool | None) -> str:
    """A motion's clearance verdict for the table (``None``: collisions not checked)."""
    if clear is None:
        return "not checked"
    return "yes (hulls)" if clear else "NO"


def _search_line(motion: dict[str, Any]) -> str:
    """What the recoverability planner searched, in one line."""
    s = motion["search"]
    changes = "1 lane change" if s["switches"] == 1 else f"{s['switches']} lane changes"
    return (
        f"recoverability: {s['lanes']} lanes (the two motions, and the minimum-norm motions from "
        f"{s['lanes'] - 2} poses {motion['lane_spacing']:g} apart along the start's self-motion), "
        f"{s['scored']} (lane, time) pairs scored, {changes}, {s['seconds']:.1f} s"
    )
