"""The commands about one arm: ``ftarm robots``, ``ftarm audit`` and ``ftarm lock``."""

from __future__ import annotations

import contextlib
from typing import Any

import click

from ftarm._kernels import SMALL_BATCH, WORKSPACE
from ftarm.cli.options import (
    CONTEXT,
    Placement,
    RobotRef,
    _direction,
    _progress,
    cell_options,
    clearance_option,
    compile_kernels_once,
    echo_structure,
    emit_json,
    executor_options,
    joint_unit,
    load_cell_choice,
    load_robot,
    next_step,
    offset_note,
    open_placement,
    physical_line,
    pose_options,
    q_line,
    resolve_q,
    robot_options,
)
from ftarm.defaults import DEFAULT_MAX_SAMPLES, TABLE_FORMATS
from ftarm.io.report import format_table


@click.command("robots", context_settings=CONTEXT)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of a table.")
def robots_cmd(as_json: bool) -> None:
    """List the arms of the registry: name, joints n, tip frame, default task, L, description."""
    from ftarm.arm.registry import registry

    entries = []
    from ftarm.arm.arm import load_arm

    for spec in registry().values():
        arm = load_arm(spec.name)
        entries.append(
            {
                "robot": spec.name,
                "n": arm.n,
                "joint_names": list(arm.joint_names),
                "tip": spec.tip,
                "task": spec.task,
                "length": spec.length,
                "description": spec.description,
                "source": spec.source,
                "origin": spec.origin,
                "poses": sorted(arm.poses),
            }
        )
    if as_json:
        emit_json({"robots": entries})
        return
    click.echo(
        format_table(
            ["robot", "n", "tip", "task", "L [m]", "description"],
            [
                [e["robot"], e["n"], e["tip"], e["task"], e["length"], e["description"]]
                for e in entries
            ],
        )
    )


@click.command("audit", context_settings=CONTEXT)
@robot_options
@pose_options()
@click.option(
    "--failures", default=1, show_default=True, type=int, help="Joints locked at once (k)."
)
@click.option(
    "--failure",
    "failure_mode",
    metavar="MODE",
    help="How each joint fails, at one pose: locked, free (swings under gravity) or "
    "slow:ALPHA (keeps ALPHA of its speed); with the speed left in m/s and rad/s.",
)
@click.option(
    "--velocity-limits",
    metavar="V1,...,Vn",
    help="Joint velocity limits [rad/s or m/s] for --failure (default: the description's).",
)
@click.option(
    "--max-subsets",
    default=10_000,
    show_default=True,
    type=int,
    help="Refuse more than this many locked subsets C(n, k) per pose.",
)
@click.option(
    "--samples", type=int, help="Workspace audit: number of Sobol poses within the limits."
)
@click.option(
    "--max-samples",
    default=DEFAULT_MAX_SAMPLES,
    show_default=True,
    type=click.IntRange(min=1),
    help="Refuse a workspace audit of more poses (it keeps 24 bytes per pose).",
)
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(min=0),
    help="Seed of the Sobol sequence.",
)
@click.option(
    "--threshold",
    default=0.1,
    show_default=True,
    type=float,
    help="Workspace audit: worst case (unitless) counted as acceptable.",
)
@click.option(
    "--trajectory",
    type=click.Path(dir_okay=False),
    help="Trajectory CSV: a header of joint names (and optionally time [s]), a row per step.",
)
@cell_options
@clearance_option
@click.option(
    "--collision-free",
    is_flag=True,
    help="Workspace audit: measure only the poses --clearance clear of the arm itself and its "
    "cell (convex hulls), and report the share that fail.",
)
@click.option(
    "--time-column",
    default="time",
    show_default=True,
    help="Trajectory: the name of its time column [s] ('' for none); the other columns are joints.",
)
@click.option(
    "--out", type=click.Path(file_okay=False), help="Folder for the table and PNG outputs."
)
@click.option(
    "--format",
    "table_format",
    type=click.Choice(TABLE_FORMATS),
    help="Workspace audit: the per-pose table in --out as csv (default) or parquet (needs "
    "pyarrow: pip install 'ftarm[parquet]').",
)
@click.option("--force", is_flag=True, help="Replace existing output files.")
@executor_options
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of tables.")
def audit_cmd(
    ref: RobotRef,
    pose_name: str | None,
    q_text: str | None,
    allow_outside_limits: bool,
    failures: int,
    max_subsets: int,
    failure_mode: str | None,
    velocity_limits: str | None,
    samples: int | None,
    max_samples: int,
    seed: int,
    threshold: float,
    trajectory: str | None,
    time_column: str,
    cell_file: str | None,
    no_cell: bool,
    srdf: str | None,
    clearance: float,
    collision_free: bool,
    out: str | None,
    table_format: str | None,
    force: bool,
    placement: Placement,
    as_json: bool,
) -> None:
    """Audit ROBOT's fault tolerance at a pose, along a trajectory, or over its workspace.

    At a pose: a row per joint with the dexterity left after its failure (f_sigma_m), its share
    of the healthy sigma_m, the range and null-space shares R_i and N_i, the relative
    manipulability and the task direction that loses most; then the worst case, the critical
    joint, the index (worst case / sigma_1), the ideal sqrt((n-m)/n) and the efficiency; and
    the closest pair of links (or link and obstacle of the cell) on the exact meshes. Along a
    trajectory, the same clearance at every step.
    """
    from ftarm.cell.collision import arm_collision_model, has_geometry_source

    _check_modes(samples, trajectory, pose_name, q_text, table_format, placement)
    if failure_mode is not None or velocity_limits is not None:
        _audit_failure_mode(
            ref,
            pose_name,
            q_text,
            allow_outside_limits,
            failure_mode,
            velocity_limits,
            as_json,
            (samples, trajectory, failures, out),
        )
        return
    if collision_free and samples is None:
        raise click.UsageError("--collision-free goes with --samples")
    if not clearance >= 0:
        raise click.BadParameter(f"must be >= 0 [m], got {clearance:g}", param_hint="--clearance")
    cell = load_cell_choice(cell_file, no_cell)
    arm = load_robot(ref)
    model = None
    if has_geometry_source(arm.kin):
        model = arm_collision_model(arm, cell=cell, srdf=srdf)
    collisions = model if model is not None and model.n_pairs else None
    if samples is not None:
        _audit_workspace(
            arm,
            samples,
            seed,
            threshold,
            failures,
            max_subsets,
            out,
            force,
            placement,
            as_json,
            table_format or "csv",
            max_samples,
            (collisions, clearance) if collision_free else None,
        )
        return
    if trajectory is not None:
        _audit_trajectory(
            arm,
            trajectory,
            failures,
            max_subsets,
            allow_outside_limits,
            out,
            force,
            as_json,
            time_column or None,
            collisions,
        )
        return
    if out is not None:
        raise click.UsageError("--out goes with --samples or --trajectory")
    _audit_pose(arm, pose_name, q_text, allow_outside_limits, failures, max_subsets, as_json, model)


def _audit_failure_mode(
    ref: RobotRef,
    pose_name: str | None,
    q_text: str | None,
    allow: bool,
    failure_mode: str | None,
    velocity_limits: str | None,
    as_json: bool,
    others: tuple[Any, ...],
) -> None:
    """``audit --failure MODE`` at one pose (one failure at a time; no collision model)."""
    from ftarm.cli.failure_modes import print_failure_mode

    samples, trajectory, failures, out = others
    if failure_mode is None:
        raise click.UsageError("--velocity-limits goes with --failure")
    if samples is not None or trajectory is not None or out is not None:
        raise click.UsageError(
            "--failure audits one pose: not with --samples, --trajectory or --out"
        )
    if failures != 1:
        raise click.UsageError("--failure is for one failed joint at a time (--failures 1)")
    print_failure_mode(
        load_robot(ref), pose_name, q_text, allow, failure_mode, velocity_limits, as_json
    )


def _check_modes(
    samples: int | None,
    trajectory: str | None,
    pose_name: str | None,
    q_text: str | None,
    table_format: str | None,
    placement: Placement,
) -> None:
    """Usage errors of ``audit``: the options of one mode given with another."""
    if samples is not None and trajectory is not None:
        raise click.UsageError("give --samples or --trajectory, not both")
    if (samples is not None or trajectory is not None) and (
        pose_name is not None or q_text is not None
    ):
        raise click.UsageError(
            "--pose and --q are for one pose; not with --samples or --trajectory"
        )
    if table_format is not None and samples is None:
        raise click.UsageError("--format goes with --samples (a workspace audit)")
    if placement.given and samples is None:
        raise click.UsageError("--workers and --scheduler go with --samples")


def _audit_pose(
    arm: Any,
    pose_name: str | None,
    q_text: str | None,
    allow: bool,
    failures: int,
    max_subsets: int,
    as_json: bool,
    model: Any,
) -> None:
    """``audit`` at one pose: a row per joint (or per locked subset), the summary, and the
    closest pair of the collision ``model`` (``None`` for an arm without collision geometry)."""
    from ftarm.audit.audit import audit_pose

    q, label = resolve_q(arm, pose_name, q_text, allow)
    result = audit_pose(
        arm,
        q,
        failures=failures,
        within_limits=not allow,
        max_subsets=max_subsets,
        collisions=model if model is not None and model.n_pairs else None,
    )
    if as_json:
        emit_json(result.to_dict())
        return
    ft = result.measures
    rows_names = arm.task.row_names
    click.echo(
        f"{arm.name} at {label}: task {arm.task.name} (m = {arm.m}: {' '.join(rows_names)}), "
        f"n = {arm.n}, L = {arm.length} m, tip {arm.tip}"
    )
    click.echo(q_line(arm, q))
    click.echo("sigma = [" + ", ".join(f"{v:.4f}" for v in ft.sigma) + "]\n")
    head, rows = _pose_rows(arm, ft)
    click.echo(format_table(head, rows, digits=4))
    crit = "+".join(arm.joint_names[j] for j in ft.critical_subset)
    click.echo(
        f"\nworst case {float(ft.worst_case):.4f} (critical: {crit}); "
        f"index {float(ft.index):.4f}; ideal {ft.ideal:.4f}; efficiency {float(ft.efficiency):.3f}"
    )
    click.echo(physical_line(arm, float(ft.worst_case)))
    capped = offset_note(arm, q, failures, max_subsets)
    if capped is not None:
        click.echo(capped)
    if ft.ideal == 0:
        click.echo(
            f"note: {arm.name} has no redundancy for this task (n - k + 1 <= m): any failure of "
            f"{failures} joint(s) leaves it unable to move in some direction"
        )
        click.echo(next_step(arm.task.name))
    click.echo(_clearance_line(result.clearance, model))
    echo_structure(result.structure)


def _pose_rows(arm: Any, ft: Any) -> tuple[list[str], list[list[Any]]]:
    """The table of a pose audit: one row per joint, or the 15 weakest locked subsets."""
    rows_names = arm.task.row_names
    share = ft.locked_share
    if ft.failures == 1:
        rows = [
            [
                name,
                ft.locked_sigma_min[i],
                f"{100 * share[i]:.1f} %",
                ft.range_share[i],
                ft.null_share[i],
                ft.relative_manipulability[i],
                _direction(ft.directions[i], rows_names),
            ]
            for i, name in enumerate(arm.joint_names)
        ]
        head = ["locked joint", "f_sigma_m", "left", "R_i", "N_i", "rel. manip.", "worst direction"]
    else:
        import numpy as np

        order = np.argsort(ft.locked_sigma_min)[:15]
        rows = [
            [
                "+".join(arm.joint_names[j] for j in ft.subsets[i]),
                ft.locked_sigma_min[i],
                f"{100 * share[i]:.1f} %",
                _direction(ft.directions[i], rows_names),
            ]
            for i in order
        ]
        head = ["locked joints (15 weakest)", "f_sigma_m", "left", "worst direction"]
    return head, rows


def _clearance_line(clearance: Any, model: Any) -> str:
    """One line: the closest pair and its distance, or why there is none."""
    if clearance is None or clearance.closest is None:
        return "collisions: not checked (this arm has no collision geometry)"
    a, b = clearance.closest.pair
    state = "IN CONTACT" if clearance.in_collision else "clear"
    rule = (
        ""
        if model.pair_source != "inferred"
        else " (no SRDF: adjacent links and pairs touching at every sampled pose are not tested;"
        " pass --srdf FILE)"
    )
    line = (
        f"clearance {clearance.min_distance * 1e3:.1f} mm between {a} and {b} (exact meshes, "
        f"cell: {model.cell.source}): {state}{rule}"
    )
    return line if model.misplaced is None else f"{line}\nwarning: {model.misplaced}"


def _audit_workspace(
    arm: Any,
    samples: int,
    seed: int,
    threshold: float,
    failures: int,
    max_subsets: int,
    out: str | None,
    force: bool,
    placement: Placement,
    as_json: bool,
    table_format: str = "csv",
    max_samples: int = DEFAULT_MAX_SAMPLES,
    clear_of: tuple[Any, float] | None = None,
) -> None:
    from ftarm.audit.audit import audit_workspace, check_collision_free, check_workspace
    from ftarm.io.tables import table_suffix, workspace_table

    check_workspace(arm, samples, threshold, failures, max_subsets, max_samples)
    if clear_of is not None and clear_of[0] is not None:
        check_collision_free(arm, clear_of[0], clear_of[1])
    suffix = table_suffix(table_format)
    if table_format == "parquet":
        from ftarm.io.tables import pyarrow_modules

        pyarrow_modules()  # refuse before any work when pyarrow is missing
    compile_kernels_once(WORKSPACE)
    table_path, png_path = _workspace_paths(arm.name, out, suffix, force)
    with contextlib.ExitStack() as stack:
        sink = None
        if table_path is not None:
            sink = stack.enter_context(
                workspace_table(
                    table_path,
                    arm.joint_names,
                    failures=failures,
                    format=table_format,  # type: ignore[arg-type]
                    force=force,
                )
            )
        executor = stack.enter_context(open_placement(placement))
        bar = stack.enter_context(_progress(samples, f"{arm.name}: auditing {samples} poses"))
        result = audit_workspace(
            arm,
            samples,
            seed=seed,
            threshold=threshold,
            failures=failures,
            max_subsets=max_subsets,
            max_samples=max_samples,
            progress=bar.update,
            sink=sink,
            executor=executor,
            clear_of=None if clear_of is None else clear_of[0],
            clearance=0.0 if clear_of is None else clear_of[1],
        )
    note = executor.summary()
    if note is not None:
        click.echo(note, err=True)
    if png_path is not None:
        from ftarm.audit.figures import workspace_figure

        workspace_figure(result, png_path, force=force)
    payload = result.to_dict()
    if out is not None:
        payload["table"] = str(table_path)
        payload["table_format"] = table_format
        if table_format == "csv":
            payload["csv"] = str(table_path)
        payload["figure"] = str(png_path)
    if as_json:
        emit_json(payload)
        return
    _echo_workspace(arm, result, payload, seed, threshold, failures)
    if out is not None:
        click.echo(f"\nwrote {table_path} and {png_path}")


def _workspace_paths(name: str, out: str | None, suffix: str, force: bool) -> tuple[Any, Any]:
    """The workspace audit's table and figure paths in ``out`` (checked), or ``(None, None)``."""
    from ftarm.io.files import output_paths

    if out is None:
        return None, None
    paths = output_paths(
        out, {"table": f"{name}_workspace{suffix}", "figure": f"{name}_workspace.png"}, force=force
    )
    return paths["table"], paths["figure"]


def _echo_workspace(
    arm: Any, result: Any, payload: dict[str, Any], seed: int, threshold: float, failures: int
) -> None:
    """The workspace audit's text output: percentiles, threshold share, critical joints."""
    wc, ix = result.worst_case_distribution, result.index_distribution
    click.echo(
        f"{arm.name}: {result.samples} Sobol poses (seed {seed}), task {arm.task.name} "
        f"(m = {arm.m}), n = {arm.n}, L = {arm.length} m, {failures} locked joint(s)"
    )
    free = payload["collision_free"]
    if free is not None:
        click.echo(
            f"only poses {free['clearance'] * 1e3:g} mm clear of the arm and its cell: "
            f"{free['rejected']} of {free['drawn']} drawn ({100 * free['rejected_share']:.1f} %) "
            "failed and were not measured"
        )
    click.echo("")
    head = ["", *[f"p{p}" for p in wc.percentiles]]
    click.echo(
        format_table(
            head,
            [
                ["worst case", *wc.percentiles.values()],
                ["index", *ix.percentiles.values()],
            ],
            digits=4,
        )
    )
    click.echo(
        f"\nideal {result.ideal:.4f}; median efficiency {payload['efficiency_median']:.3f}; "
        f"{100 * result.above_threshold:.1f} % of poses above threshold {threshold:g}"
    )
    click.echo(f"median {physical_line(arm, wc.median)}\n")
    shares = payload["critical_share"]
    click.echo(
        format_table(
            ["critical joint", "share of poses"],
            [[k, f"{100 * v:.1f} %"] for k, v in shares.items()],
        )
    )
    echo_structure(result.structure, blank_line=True)


def _audit_trajectory(
    arm: Any,
    trajectory: str,
    failures: int,
    max_subsets: int,
    allow: bool,
    out: str | None,
    force: bool,
    as_json: bool,
    time_column: str | None = "time",
    collisions: Any = None,
) -> None:
    from ftarm.audit.audit import audit_trajectory, read_trajectory
    from ftarm.io.files import check_writable, prepare_folder

    png_path = None
    if out is not None:
        png_path = check_writable(prepare_folder(out) / f"{arm.name}_trajectory.png", force=force)
    Q, time = read_trajectory(trajectory, arm.joint_names, time_column=time_column)
    if len(Q) >= SMALL_BATCH:
        compile_kernels_once()
    result = audit_trajectory(
        arm,
        Q,
        time,
        failures=failures,
        within_limits=not allow,
        max_subsets=max_subsets,
        collisions=collisions,
    )
    if png_path is not None:
        from ftarm.audit.figures import trajectory_figure

        trajectory_figure(result, png_path, force=force)
    payload = result.to_dict()
    if png_path is not None:
        payload["figure"] = str(png_path)
    if as_json:
        emit_json(payload)
        return
    unit = "s" if result.has_time else "step"
    distances = payload.get("min_distance", [None] * len(payload["time"]))
    rows = [
        [f"{t:g}", w, c, "-" if d is None else f"{d * 1e3:.1f}"]
        for t, w, c, d in zip(
            payload["time"],
            payload["worst_case"],
            payload["critical_joint"],
            distances,
            strict=True,
        )
    ]
    if len(rows) > 40:
        stride = -(-len(rows) // 40)
        rows = rows[::stride]
        click.echo(f"(every {stride}th of {payload['steps']} steps)")
    click.echo(
        format_table(
            [f"time [{unit}]", "worst case", "critical joint", "clearance [mm]"], rows, digits=4
        )
    )
    when = (
        f"at {payload['weakest_time']:g} s" if result.has_time else "(the file has no time column)"
    )
    click.echo(
        f"\nweakest step {payload['weakest_step']} {when}: "
        f"worst case {payload['weakest_worst_case']:.4f} (critical: "
        f"{payload['weakest_critical_joint']}); ideal {payload['ideal']:.4f}"
    )
    click.echo(physical_line(arm, payload["weakest_worst_case"]))
    if "closest_step" in payload:
        a, b = payload["closest_step_pair"]
        click.echo(
            f"closest step {payload['closest_step']}: {payload['closest_distance'] * 1e3:.1f} mm "
            f"between {a} and {b} (exact meshes); {payload['colliding_steps']} step(s) in contact"
        )
    echo_structure(result.structure)
    if png_path is not None:
        click.echo(f"wrote {png_path}")


@click.command("lock", context_settings=CONTEXT)
@robot_options
@click.option("--joint", required=True, help="The arm joint that fails and is locked.")
@click.option("--at", "value", required=True, type=float, help="Its locked value [rad or m].")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Output URDF file.")
@click.option("--force", is_flag=True, help="Replace an existing output file.")
@click.option("--allow-outside-limits", is_flag=True, help="Accept a value outside the limits.")
def lock_cmd(
    ref: RobotRef,
    joint: str,
    value: float,
    out: str,
    force: bool,
    allow_outside_limits: bool,
) -> None:
    """Write ROBOT's URDF with one joint fixed at a value, for planners and simulators.

    The joint's motion at that value is folded into its origin, so the links stay where they
    were; the rest of the file is unchanged.
    """
    from ftarm.failure.lock import write_locked_urdf

    arm = load_robot(ref)
    path = write_locked_urdf(
        arm, joint, value, out, force=force, within_limits=not allow_outside_limits
    )
    unit = joint_unit(arm, arm.joint_names.index(joint)) if joint in arm.joint_names else ""
    click.echo(f"wrote {path}: {arm.name} with {joint} fixed at {value:g} {unit}".rstrip())
