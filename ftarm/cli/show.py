"""``ftarm show``: the arm in a 3-D scene with a joint locked, live or as one HTML page.

The command parses and prints; :mod:`ftarm.viewer` draws.
"""

from __future__ import annotations

import sys
import time
import webbrowser
from typing import Any

import click

from ftarm.cli.options import (
    CONTEXT,
    RobotRef,
    compile_kernels_once,
    load_robot,
    pose_options,
    resolve_q,
    robot_options,
)

#: Search budget [s] of ``--pose best``.
BEST_POSE_BUDGET = 1.0


def _wait() -> None:
    """Block until Ctrl-C (a function of its own so that tests can replace it)."""
    while True:
        time.sleep(3600)


def _pose(arm: Any, pose_name: str | None, q_text: str | None, allow: bool) -> tuple[Any, str]:
    if pose_name == "best":
        if q_text is not None:
            raise click.UsageError("give --pose or --q, not both")
        from ftarm.optimize import optimize_pose

        compile_kernels_once()
        click.echo(
            f"searching the most fault-tolerant pose (about {BEST_POSE_BUDGET:g} s)...", err=True
        )
        return optimize_pose(arm, budget=BEST_POSE_BUDGET).q, "the best pose (ftarm optimize)"
    return resolve_q(arm, pose_name, q_text, allow)


@click.command("show", context_settings=CONTEXT)
@robot_options
@click.option(
    "--lock", "lock", help="The joint that fails and locks: its name or number (1 = root)."
)
@pose_options(
    best=f"the most fault-tolerant pose ftarm optimize finds in about {BEST_POSE_BUDGET:g} s"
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
    all_joints: bool,
    motion: str | None,
    radius: float,
    scale: float | None,
    html_path: str | None,
    force: bool,
    open_browser: bool,
) -> None:
    """Show ROBOT in 3-D with a joint locked: the link, the ellipsoids, the worst direction.

    The arm is drawn from its URDF meshes at the pose, the locked joint's link in magenta. At
    the tip: the healthy tip-velocity ellipsoid (green; position part, joint speeds of norm
    1) and the one left after the failure (orange), at one scale, and an arrow (blue) along
    the worst-case direction; a legend gives the numbers. --all steps through every joint;
    --motion circle animates a small circle at the tip with the joint frozen.

    Without --html, meshcat's server starts on 127.0.0.1 only and the command prints the URL
    and serves until Ctrl-C. With --html FILE it writes one page that opens offline.
    """
    from ftarm import viewer
    from ftarm.files import check_writable

    if all_joints and motion is not None:
        raise click.UsageError("give --all or --motion, not both")
    if lock is None and not all_joints:
        raise click.UsageError("give the joint to lock with --lock JOINT (or --all)")
    if all_joints and lock is not None:
        raise click.UsageError("--all locks every joint in turn; leave out --lock")
    if html_path is not None:
        check_writable(html_path, force=force)
    elif force:
        raise click.UsageError("--force goes with --html")
    arm = load_robot(ref)
    joint = None if lock is None else arm.joint_names[viewer.joint_index(arm, lock)]
    q, label = _pose(arm, pose_name, q_text, allow_outside_limits)

    viz = viewer.offline_visualizer() if html_path is not None else viewer.start_server()
    try:
        if all_joints:
            infos = viewer.animate_all_failures(viz, arm, q, scale=scale, label=label)
            lines = [f"{arm.name} at {label}: every joint's failure in turn"] + [
                f"  {i.joint}: f_sigma_m = {i.locked:.4f} ({100 * i.share:.1f} % left)"
                for i in infos
            ]
            title = f"ftarm show {arm.name} --all"
        elif motion == "circle":
            assert joint is not None
            circle = viewer.animate_circle(viz, arm, q, joint, radius=radius, label=label)
            lines = circle.legend_text()
            title = f"ftarm show {arm.name} --lock {joint} --motion circle"
        else:
            assert joint is not None
            info = viewer.show_locked_joint(viz, arm, q, joint, scale=scale, label=label)
            lines = info.legend_text()
            title = f"ftarm show {arm.name} --lock {joint}"
        for line in lines:
            click.echo(line)
        if html_path is not None:
            from ftarm.files import atomic_write

            page = viewer.page_html(viz, title=title)
            path = atomic_write(html_path, page, force=force)
            size = len(page.encode("utf-8")) / 1e6
            click.echo(f"wrote {path} ({size:.1f} MB, self-contained: opens offline)")
            return
        url = viz.url()
        click.echo(f"\nmeshcat is serving the scene at {url} (on {viewer.LOOPBACK} only)")
        click.echo("press Ctrl-C to stop")
        if open_browser:
            webbrowser.open(url, new=2)
        try:
            _wait()
        except KeyboardInterrupt:
            click.echo("stopped", err=True)
            raise click.exceptions.Exit(130) from None  # Ctrl-C: the status of an interrupt
    finally:
        viewer.stop_server(viz)
        sys.stdout.flush()
