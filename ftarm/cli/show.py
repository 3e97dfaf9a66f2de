"""``ftarm show``: the arm in a 3-D scene with a joint locked, live or as one HTML page.

The command parses and prints; :mod:`ftarm.viewer` draws.
"""

from __future__ import annotations

import sys
import time
import webbrowser
from dataclasses import dataclass
from typing import Any

import click

from ftarm.cli.options import (
    CONTEXT,
    RobotRef,
    cell_options,
    load_cell_choice,
    load_robot,
    pose_options,
    resolve_pose,
    robot_options,
)
from ftarm.defaults import DEFAULT_EFFORT


def _wait() -> None:
    """Block until Ctrl-C (a function of its own so that tests can replace it)."""
    while True:
        time.sleep(3600)


def _check_options(
    lock: str | None,
    all_joints: bool,
    motion: str | None,
    html_path: str | None,
    force: bool,
    map_file: str | None,
    plan: tuple[str | None, str | None, float | None] = (None, None, None),
) -> None:
    """Usage errors of ``show``, before anything is loaded or started."""
    plan_file = plan[0]
    _check_plan_options(lock, all_joints, motion, map_file, plan)
    if plan_file is not None:
        map_file = plan_file  # a plan needs no --lock
    _check_lock_options(lock, all_joints, motion, map_file)
    _check_html_options(html_path, force)


def _check_plan_options(
    lock: str | None,
    all_joints: bool,
    motion: str | None,
    map_file: str | None,
    plan: tuple[str | None, str | None, float | None],
) -> None:
    """Usage errors of ``--plan``, ``--fail`` and ``--at-time`` (``plan`` holds the three)."""
    plan_file, fail, at_time = plan
    if plan_file is not None and (lock or all_joints or motion or map_file):
        raise click.UsageError("--plan shows a plan; leave out --lock, --all, --motion and --map")
    if plan_file is None and (fail is not None or at_time is not None):
        raise click.UsageError("--fail and --at-time go with --plan")
    if at_time is not None and fail is None:
        raise click.UsageError("--at-time goes with --fail JOINT")


def _check_lock_options(
    lock: str | None, all_joints: bool, motion: str | None, map_file: str | None
) -> None:
    """Usage errors of ``--lock``, ``--all`` and ``--motion`` (a map, or a plan given as
    ``map_file``, names the joint itself)."""
    if all_joints and motion is not None:
        raise click.UsageError("give --all or --motion, not both")
    if lock is None and not all_joints and map_file is None:
        raise click.UsageError("give the joint to lock with --lock JOINT (or --all)")
    if all_joints and lock is not None:
        raise click.UsageError("--all locks every joint in turn; leave out --lock")


def _check_html_options(html_path: str | None, force: bool) -> None:
    """Usage errors of ``--html`` and ``--force``; an ``--html`` file that cannot be written."""
    from ftarm.io.files import check_writable

    if html_path is not None:
        check_writable(html_path, force=force)
    elif force:
        raise click.UsageError("--force goes with --html")


def _draw(
    viz: Any,
    arm: Any,
    q: Any,
    joint: str | None,
    motion: str | None,
    radius: float,
    scale: float | None,
    label: str,
) -> tuple[list[str], str]:
    """Draw the scene (every failure when ``joint`` is None); its legend lines and title."""
    from ftarm import viewer

    if joint is None:
        infos = viewer.animate_all_failures(viz, arm, q, scale=scale, label=label)
        lines = [f"{arm.name} at {label}: every joint's failure in turn"] + [
            f"  {i.joint}: f_sigma_m = {i.locked:.4f} ({100 * i.share:.1f} % left)" for i in infos
        ]
        return lines, f"ftarm show {arm.name} --all"
    if motion == "circle":
        circle = viewer.animate_circle(viz, arm, q, joint, radius=radius, label=label)
        return list(circle.legend_text()), f"ftarm show {arm.name} --lock {joint} --motion circle"
    info = viewer.show_locked_joint(viz, arm, q, joint, scale=scale, label=label)
    return list(info.legend_text()), f"ftarm show {arm.name} --lock {joint}"


def _clearance_lines(viz: Any, model: Any, q: Any) -> list[str]:
    """Draw the closest pair (a line between its witness points); the legend line for it."""
    import numpy as np

    from ftarm import viewer
    from ftarm.cell.collision import Clearance

    report = model.check(q) if model is not None else Clearance(np.inf, None, False, "mesh")
    viewer.draw_closest_pair(viz, report)
    if report.closest is None:
        return ["clearance: this arm has no collision geometry; nothing to draw"]
    a, b = report.closest.pair
    return [
        f"closest pair: {a} and {b}, {report.min_distance * 1e3:.1f} mm apart "
        "(exact meshes; the red line)"
    ]


def _map_lines(viz: Any, work: Any, path: Any, arm: Any) -> list[str]:
    """Draw a map's reachable cells on the scale of its PNG (its smallest to its largest value,
    the ideal marked); the legend lines that say what was drawn."""
    import numpy as np

    from ftarm import viewer
    from ftarm.io.figures import data_scale
    from ftarm.measures.locked import ideal_worst_case

    rows = np.flatnonzero(work.reachable)
    best = work.best_cell
    failures = max(len(c.split("+")) for c in work.critical if c)  # "a+b": two failures
    ideal = ideal_worst_case(arm.m, arm.n, failures) if failures < arm.n else None
    drawn = viewer.draw_map(
        viz,
        work.centres[rows],
        work.value[rows],
        work.cell_size,
        scale=data_scale(work.value[rows], ideal),
        best=int(np.searchsorted(rows, best)),
        label="best value in the cell (unitless)",
    )
    c = work.centres[best]
    return [
        f"map {path}: {len(rows)} reachable cells of {work.cell_size:g} m, {drawn.text} "
        f"(viridis, {drawn.scale.vmin:.4f} to {drawn.scale.vmax:.4f}, as the map's PNG); the "
        f"best cell (red outline) at ({c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f}) m, value "
        f"{work.value[best]:.4f}, critical {work.critical[best]}"
    ]


@click.command("show", context_settings=CONTEXT)
@robot_options
@click.option(
    "--lock", "lock", help="The joint that fails and locks: its name or number (1 = root)."
)
@pose_options(
    best="the pose ftarm optimize finds with the same --seed, --effort and cell (the same q)"
)
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(min=0),
    help="Seed of the search of --pose best (as ftarm optimize).",
)
@click.option(
    "--effort",
    default=DEFAULT_EFFORT,
    show_default=True,
    type=float,
    help="Work of the search of --pose best (unitless; as ftarm optimize).",
)
@click.option(
    "--all", "all_joints", is_flag=True, help="Animate the failure of every joint in turn."
)
@click.option(
    "--motion",
    type=click.Choice(["circle"]),
    help="circle: the arm, joint frozen, follows a small circle at the tip with the other "
    "joints, beside a faint healthy copy; the legend gives the tracking errors.",
)
@click.option(
    "--radius",
    default=0.03,
    show_default=True,
    type=click.FloatRange(min=0, min_open=True),
    help="Radius of the --motion circle [m].",
)
@click.option(
    "--scale",
    type=click.FloatRange(min=0, min_open=True),
    help="Ellipsoid drawing scale [m per m/s] (default: the healthy ellipsoid's largest "
    "semi-axis is 15 % of the arm's reach).",
)
@click.option(
    "--html",
    "html_path",
    type=click.Path(dir_okay=False),
    help="Write one self-contained page (meshes embedded, opens offline) instead of serving.",
)
@cell_options
@click.option(
    "--clearance",
    "show_clearance",
    is_flag=True,
    help="Draw the closest pair of links (or link and obstacle) as a red line between its "
    "witness points (exact meshes), and print its distance.",
)
@click.option(
    "--map",
    "map_file",
    type=click.Path(dir_okay=False, exists=True),
    help="A map's CSV (ftarm map): its best cells as solid cubes and the others as points, "
    "on the scale of the map's PNG (a colour bar in the page), around the arm drawn at the "
    "best cell's pose with that cell's critical joint locked (unless --pose/--q/--lock).",
)
@click.option(
    "--limits",
    "limits_file",
    type=click.Path(dir_okay=False, exists=True),
    help="A limits JSON (ftarm limits --out): the failure-tolerant cells as green cubes, the "
    "stranded ones as orange points, and the artificial ranges as bars inside the joint "
    "limits, around the arm at a tolerant cell's healthy pose with the most narrowed joint "
    "locked (unless --pose/--q/--lock).",
)
@click.option(
    "--plan",
    "plan_file",
    type=click.Path(dir_okay=False, exists=True),
    help="A plan's JSON (ftarm plan --out): the arm follows the planned motion along its path.",
)
@click.option(
    "--fail",
    help="With --plan: this joint (name or number) fails and locks; the others finish the path "
    "beside a faint healthy copy.",
)
@click.option(
    "--at-time",
    type=float,
    help="With --fail: the failure time [s] (the nearest waypoint; default: the start).",
)
@click.option("--force", is_flag=True, help="Replace an existing --html file.")
@click.option(
    "--open/--no-open",
    "open_browser",
    default=False,
    show_default=True,
    help="Live mode: open the page in the default browser.",
)
def show_cmd(
    ref: RobotRef,
    lock: str | None,
    pose_name: str | None,
    q_text: str | None,
    allow_outside_limits: bool,
    seed: int,
    effort: float,
    all_joints: bool,
    motion: str | None,
    radius: float,
    scale: float | None,
    html_path: str | None,
    cell_file: str | None,
    no_cell: bool,
    srdf: str | None,
    show_clearance: bool,
    map_file: str | None,
    limits_file: str | None,
    plan_file: str | None,
    fail: str | None,
    at_time: float | None,
    force: bool,
    open_browser: bool,
) -> None:
    """Show ROBOT in 3-D with a joint locked: the link, the ellipsoids, the worst direction.

    The arm is drawn from its URDF meshes at the pose, the locked joint's link in magenta. At
    the tip: the healthy tip-velocity ellipsoid (green; position part, joint speeds of norm 1)
    and the one left after the failure (outlined, in a colour far from the arm's own), at one
    scale, and an arrow (blue) along the worst-case direction; a legend gives the numbers. --all
    steps through every joint; --motion circle animates a small circle at the tip with the joint
    frozen. The cell's obstacles are drawn in grey (the registry arm's mounting plane by
    default; --cell FILE, --no-cell); --clearance draws the closest pair. --plan plays a plan of
    ftarm plan, and with --fail JOINT --at-time T the recovery after that failure.

    Without --html, meshcat's server starts on 127.0.0.1 only and the command prints the URL
    and serves until Ctrl-C. With --html FILE it writes one page that opens offline.
    """
    from ftarm import viewer

    if map_file is not None and limits_file is not None:
        raise click.UsageError("give --map or --limits, not both")
    _check_options(
        lock,
        all_joints,
        motion,
        html_path,
        force,
        map_file or limits_file,
        (plan_file, fail, at_time),
    )
    if plan_file is not None:
        _show_plan(ref, plan_file, fail, at_time, html_path, force, open_browser)
        return
    from pathlib import Path

    from ftarm.cell.constraints import Constraints

    cell = load_cell_choice(cell_file, no_cell)
    arm = load_robot(ref)
    start = _map_start(map_file, arm, lock, all_joints, pose_name, q_text)
    design = None
    if limits_file is not None:
        design, start = _limits_start(limits_file, arm, lock, all_joints, pose_name, q_text)
        if ref.task is None and ref.length is None:  # the legend in the design's task
            arm = arm.with_task(design.identity.get("task"), design.identity.get("length"))
    joint = None if start.lock is None else viewer.joint_by_number(arm, start.lock)
    model = _collision_model(arm, cell, srdf)
    constraints = Constraints(cell=cell, srdf=None if srdf is None else Path(srdf))
    q, label = resolve_pose(
        arm,
        pose_name,
        start.q_text,
        allow_outside_limits,
        effort=effort,
        seed=seed,
        constraints=constraints,
    )
    if start.at_best:
        label = "the best cell of the map" if design is None else design.pose_label()

    viz = viewer.offline_visualizer() if html_path is not None else viewer.start_server()
    try:
        lines, title = _draw(viz, arm, q, joint, motion, radius, scale, label)
        lines += _overlays(viz, arm, q, model, start.work, map_file, show_clearance)
        if design is not None:
            lines += _limits_lines(viz, arm, design)
        for line in lines:
            click.echo(line)
        _publish(viz, html_path, title, force, open_browser)
    finally:
        viewer.stop_server(viz)
        sys.stdout.flush()


@dataclass(frozen=True)
class _MapStart:
    """What ``--map`` sets: the map, and the pose and the joint it implies.

    Attributes:
        work: The map read back, or ``None`` without ``--map``.
        at_best: Whether the pose is the best cell's (``--map`` without ``--pose`` or ``--q``).
        q_text: The ``--q`` text: the best cell's pose [rad or m] when ``at_best``.
        lock: The joint to lock: the best cell's critical joint unless ``--lock`` or ``--all``.
    """

    work: Any
    at_best: bool
    q_text: str | None
    lock: str | None


def _map_start(
    map_file: str | None,
    arm: Any,
    lock: str | None,
    all_joints: bool,
    pose_name: str | None,
    q_text: str | None,
) -> _MapStart:
    """Read ``--map``: the best cell's pose and critical joint, unless given otherwise.

    Raises:
        click.BadParameter: for a map without a reachable cell.
    """
    if map_file is None:
        return _MapStart(None, False, q_text, lock)
    from ftarm.workmap import read_map_csv
    from ftarm.workmap.identity import check_map_arm, check_pose_in_cell

    work = read_map_csv(map_file, arm.joint_names)
    best = work.best_cell
    if best is None:
        raise click.BadParameter(f"{map_file} has no reachable cell", param_hint="--map")
    identity, note = check_map_arm(map_file, arm)
    size = work.cell_size if identity is None else float(identity["cell_size"])
    if identity is not None or len(work.centres) > 1:  # one cube alone: its side is unknown
        check_pose_in_cell(map_file, arm, work.q[best], work.centres[best], size)
    if note is not None:
        click.echo(f"ftarm: note: {note}", err=True)
    at_best = pose_name is None and q_text is None
    if at_best:
        q_text = ",".join(repr(float(v)) for v in work.q[best])
    if lock is None and not all_joints:
        lock = work.critical[best]
    return _MapStart(work, at_best, q_text, lock)


def _limits_start(
    limits_file: str,
    arm: Any,
    lock: str | None,
    all_joints: bool,
    pose_name: str | None,
    q_text: str | None,
) -> tuple[Any, _MapStart]:
    """Read ``--limits``: the design, and a tolerant cell's pose and the most narrowed joint,
    unless given otherwise."""
    from ftarm.failure.limits_file import read_limits_file

    design = read_limits_file(limits_file, tuple(arm.joint_names))
    design.check_arm(arm)
    at_best = pose_name is None and q_text is None
    if at_best:
        q_text = ",".join(repr(float(v)) for v in design.pose())
    if lock is None and not all_joints:
        share = [
            (hi - lo) / max(float(top - bottom), 1e-12)
            for (lo, hi), bottom, top in zip(
                design.limits.values(), arm.kin.lower, arm.kin.upper, strict=True
            )
        ]
        lock = arm.joint_names[int(min(range(len(share)), key=share.__getitem__))]
    return design, _MapStart(None, at_best, q_text, lock)


def _limits_lines(viz: Any, arm: Any, design: Any) -> list[str]:
    """Draw a limits design; the legend lines that say what was drawn."""
    from ftarm import viewer

    boxes = [
        viewer.JointBox(j, lo, hi, float(bottom), float(top))
        for (j, (lo, hi)), bottom, top in zip(
            design.limits.items(), arm.kin.lower, arm.kin.upper, strict=True
        )
    ]
    drawn = viewer.draw_limits(
        viz, design.centres, design.tolerant, design.healthy, design.cube_size, boxes
    )
    narrowed = ", ".join(f"{b.name} {b.lower:.3f}:{b.upper:.3f}" for b in boxes if b.narrowed)
    return [
        f"limits {design.path}: {drawn.tolerant} failure-tolerant cells (green cubes), "
        f"{drawn.stranded} reachable inside the box but stranded (orange points); narrowed: "
        f"{narrowed or 'none'} (rad; the panel shows every range inside its limits)"
    ]


def _collision_model(arm: Any, cell: Any, srdf: str | None) -> Any:
    """The arm's collision model in the cell, or ``None`` for an arm without geometry."""
    from ftarm.cell.collision import arm_collision_model, has_geometry_source

    if not has_geometry_source(arm.kin):
        return None
    return arm_collision_model(arm, cell=cell, srdf=srdf)


def _overlays(
    viz: Any,
    arm: Any,
    q: Any,
    model: Any,
    work: Any,
    map_file: str | None,
    show_clearance: bool,
) -> list[str]:
    """Draw the cell, the map (when ``work``) and the closest pair (when ``show_clearance``)
    over the arm; the legend lines of the map and the pair."""
    from ftarm import viewer

    lines: list[str] = []
    if model is not None:
        viewer.draw_cell(viz, model.cell, extent=0.35 * viewer.reach(arm, q))
    if work is not None:
        lines += _map_lines(viz, work, map_file, arm)
    if show_clearance:
        lines += _clearance_lines(viz, model, q)
    return lines


def _publish(viz: Any, html_path: str | None, title: str, force: bool, open_browser: bool) -> None:
    """Write the scene as one page, or serve it live until Ctrl-C."""
    from ftarm import viewer

    if html_path is not None:
        path = viewer.export_html(viz, html_path, title=title, force=force)
        size = path.stat().st_size / 1e6
        click.echo(f"wrote {path} ({size:.1f} MB, self-contained: opens offline)")
        return
    url = viz.url()
    # A Ctrl-C as soon as the URL is out is a stop too (on a loaded machine it can land before
    # the wait begins): the handler covers the lines printed.
    try:
        click.echo(f"\nmeshcat is serving the scene at {url} (on {viewer.LOOPBACK} only)")
        click.echo("press Ctrl-C to stop")
        if open_browser:
            webbrowser.open(url, new=2)
        _wait()
    except KeyboardInterrupt:
        click.echo("stopped", err=True)
        raise click.exceptions.Exit(130) from None  # Ctrl-C: the status of an interrupt


def _show_plan(
    ref: RobotRef,
    plan_file: str,
    fail: str | None,
    at_time: float | None,
    html_path: str | None,
    force: bool,
    open_browser: bool,
) -> None:
    """``show --plan``: the planned motion, or with --fail the recovery after that failure."""
    from ftarm import viewer
    from ftarm.failure.plan import read_plan
    from ftarm.viewer.plan import animate_plan, plan_failure

    plan = read_plan(plan_file, load_robot(ref))
    failed = None if fail is None else viewer.joint_by_number(plan.arm, fail)
    scene = plan_failure(plan, failed, at_time)
    viz = viewer.offline_visualizer() if html_path is not None else viewer.start_server()
    try:
        animate_plan(viz, plan, scene)
        for line in scene.legend_text():
            click.echo(line)
        title = f"ftarm show {plan.arm.name} --plan" + (f" --fail {scene.joint}" if fail else "")
        _publish(viz, html_path, title, force, open_browser)
    finally:
        viewer.stop_server(viz)
        sys.stdout.flush()
