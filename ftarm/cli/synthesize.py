"""``ftarm synthesize``: build a real, loadable arm whose nominal pose is an optimal design."""

from __future__ import annotations

import math
from typing import Any

import click

from ftarm.cli.options import CONTEXT, Placement, emit_json, executor_options, open_placement
from ftarm.io.report import format_table


@click.command("synthesize", context_settings=CONTEXT)
@click.option(
    "--task",
    required=True,
    help="Task space of the arm: planar (x, y), planar-pose (x, y, wz), position or pose.",
)
@click.option("--joints", "n", required=True, type=int, help="Number of revolute joints N.")
@click.option(
    "--failures",
    default=1,
    show_default=True,
    type=int,
    help="Joints locked at once that the nominal pose is optimal for (1 or 2).",
)
@click.option(
    "--reach",
    type=float,
    help="Length of the arm's kinematic skeleton [m] (default 1; in the pose tasks not with "
    "--length).",
)
@click.option(
    "--length",
    type=float,
    help="Characteristic length L [m]. Pose tasks: it sets the size (every axis at a fixed "
    "distance from the tool in units of L); planar and position: only the unit of the rows.",
)
@click.option(
    "--min-link",
    type=float,
    help="Shortest nonzero link piece [m] (default 5 %% of the reach).",
)
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(min=0),
    help="Seed of the family search.",
)
@click.option(
    "--designs",
    type=int,
    help="Designs to try (default 16; 6 where each needs a max-min search).",
)
@click.option(
    "--out",
    required=True,
    type=click.Path(),
    help="Folder for arm.urdf, arm.srdf and arm.toml (must not exist unless --force).",
)
@click.option("--force", is_flag=True, help="Write into an existing folder, replacing the arm.")
@executor_options
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def synthesize_cmd(
    task: str,
    n: int,
    failures: int,
    reach: float | None,
    length: float | None,
    min_link: float | None,
    seed: int,
    designs: int | None,
    out: str,
    force: bool,
    placement: Placement,
    as_json: bool,
) -> None:
    """Synthesise a serial revolute arm that is optimally fault tolerant at its nominal pose.

    Chooses, among the optimal designs for (m, N) (the Givens family), one that revolute
    joints can realise, turns its joint axes into a chain (modified DH parameters) and writes
    it as a URDF (visual and collision cylinders, limits +-pi, a 'tip' frame), an SRDF and a
    registry TOML with the pose 'nominal' (q = 0). Among the realisations it prefers sensible
    links and the widest neighbourhood of the nominal pose with efficiency >= 0.9. Where
    revolute joints cannot reach the optimum (the 6-D task with 7 joints) it says so and
    builds the best realisable design. Load it back with: ftarm audit OUT/arm.toml --pose
    nominal.
    """
    from ftarm.synthesis.builder import check_request, synthesize
    from ftarm.synthesis.writer import check_output, reloaded_efficiency, write_arm

    check_request(task, n, failures)
    for label, value in (("--reach", reach), ("--length", length), ("--min-link", min_link)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise click.BadParameter(
                f"must be a positive number of metres, got {value}", param_hint=label
            )
    check_output(out, force=force)
    with open_placement(placement) as executor:
        arm = synthesize(
            task,
            n,
            failures=failures,
            seed=seed,
            reach=reach,
            length=length,
            min_link=min_link,
            designs=designs,
            executor=executor,
        )
    command = f"ftarm synthesize --task {task} --joints {n} --failures {failures} --seed {seed}"
    for label, value in (("reach", reach), ("length", length), ("min-link", min_link)):
        if value is not None:
            command += f" --{label} {value:g}"
    if designs is not None:
        command += f" --designs {designs}"
    reloaded = reloaded_efficiency(arm, failures, command=command)  # the new files, not the old
    paths = write_arm(arm, out, command=command, force=force)
    payload = {
        **arm.to_dict(),
        "files": {k: str(v) for k, v in paths.items()},
        "reloaded_efficiency": reloaded,
    }
    if as_json:
        emit_json(payload)
        return
    _print(arm, paths, reloaded)


def _print(arm: Any, paths: dict[str, Any], reloaded: float) -> None:
    import numpy as np  # not at import time: ftarm --help does not need NumPy

    click.echo(
        f"Synthesised a {arm.n}-joint arm for the {arm.task} task (m = {arm.m}), optimal for "
        f"{arm.failures} locked joint(s); seed {arm.seed}, {arm.candidates} realisations "
        f"measured ({arm.sensible} with sensible links), {arm.seconds:.1f} s\n"
    )
    click.echo("Modified DH (Craig): T = Rx(alpha) Tx(a) Rz(theta + q) Tz(d); nominal pose q = 0\n")
    rows = [
        [f"joint{i + 1}", r.a, math.degrees(r.alpha), r.d, math.degrees(r.theta)]
        for i, r in enumerate(arm.chain.dh)
    ]
    rows.append(["tip", arm.chain.tool_offset, 0.0, 0.0, 0.0])
    click.echo(
        format_table(["joint", "a [m]", "alpha [deg]", "d [m]", "theta [deg]"], rows, digits=4)
    )
    ft = arm.measures
    click.echo(
        f"\nreach {arm.reach:.4g} m, L = {arm.length:.4g} m, shortest nonzero link piece allowed "
        f"{arm.min_link:.3g} m"
    )
    click.echo(
        f"at the nominal pose: worst case {float(ft.worst_case):.6f}, index {float(ft.index):.6f}, "
        f"reference {arm.reference:.6f}, efficiency {arm.efficiency:.6f} "
        f"(loaded back from the files: {reloaded:.6f})"
    )
    if arm.attainable:
        click.echo(f"optimum attained: {arm.evidence}")
    else:
        click.echo(f"optimum NOT attainable: {arm.evidence}")
    click.echo(
        f"neighbourhood with efficiency >= 0.9: radius {arm.neighbourhood_radius:.3f} rad; "
        f"workspace median worst case {arm.workspace_median:.4f}"
    )
    if arm.violations:
        click.echo("link rules not met: " + "; ".join(arm.violations))
    sigma = np.array2string(ft.sigma, precision=4)
    click.echo(f"singular values at the nominal pose: {sigma}")
    click.echo("wrote " + ", ".join(str(p) for p in paths.values()))
    click.echo(f"load it back: ftarm audit {paths['toml']} --pose nominal")
