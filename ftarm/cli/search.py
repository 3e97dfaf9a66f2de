"""The commands that search poses: ``ftarm optimize``, ``ftarm compare`` and ``ftarm atlas``."""

from __future__ import annotations

import math
from typing import Any

import click

from ftarm.cli.options import (
    CONTEXT,
    Placement,
    RobotRef,
    _floats,
    _progress,
    _split,
    compile_kernels_once,
    emit_json,
    executor_options,
    load_robot,
    open_placement,
    pose_options,
    resolve_q,
    robot_options,
    search_options,
)
from ftarm.report import format_table


def _search(
    arm: Any,
    objective: str,
    failures: int,
    target: str | None,
    seed: int,
    budget: float,
    max_subsets: int,
) -> Any:
    from ftarm.optimize import optimize_pose

    target_values = None if target is None else _floats(target, "--target")
    compile_kernels_once()
    bars: dict[str, Any] = {}

    def progress(stage: str, done: int, total: int) -> None:
        if stage not in bars:
            label = f"{arm.name}: {'global samples' if stage == 'global' else 'local searches'}"
            bars[stage] = _progress(total, label)
            bars[stage].__enter__()
            bars[stage]._done = 0
        bar = bars[stage]
        bar.update(done - bar._done)
        bar._done = done
        if done >= total:
            bar.__exit__(None, None, None)

    return optimize_pose(
        arm,
        objective=objective,
        failures=failures,
        target=target_values,
        seed=seed,
        budget=budget,
        max_subsets=max_subsets,
        progress=progress,
    )


@click.command("optimize", context_settings=CONTEXT)
@robot_options
@search_options
@click.option("--out", type=click.Path(file_okay=False), help="Folder for the result JSON.")
@click.option("--force", is_flag=True, help="Replace existing output files.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def optimize_cmd(
    ref: RobotRef,
    objective: str,
    failures: int,
    target: str | None,
    seed: int,
    budget: float,
    max_subsets: int,
    out: str | None,
    force: bool,
    as_json: bool,
) -> None:
    """Find the pose of ROBOT that best survives its worst joint failure.

    Quasi-random global sampling within the joint limits, then local refinement of the best
    seeds in epigraph form (maximise t subject to f_sigma_m(q) >= t for every joint f) with
    analytic gradients. Deterministic for a seed and budget.
    """
    from ftarm.files import atomic_write, check_writable, dumps, prepare_folder

    arm = load_robot(ref)
    path = None
    if out is not None:
        path = check_writable(prepare_folder(out) / f"{arm.name}_best_pose.json", force=force)
    result = _search(arm, objective, failures, target, seed, budget, max_subsets)
    payload = result.to_dict()
    if path is not None:
        atomic_write(path, dumps(payload) + "\n", force=force)
        payload["file"] = str(path)
    if as_json:
        emit_json(payload)
        return
    c = result.convergence
    ft = result.measures
    click.echo(
        f"{arm.name}: best pose for {objective} with {failures} locked joint(s), task "
        f"{arm.task.name} (m = {arm.m}), n = {arm.n}, L = {arm.length} m, seed {seed}, "
        f"budget {budget:g} s\n"
    )
    click.echo(
        format_table(
            ["joint", "q [rad or m]", "lower", "upper"],
            [
                [name, result.q[i], arm.kin.lower[i], arm.kin.upper[i]]
                for i, name in enumerate(arm.joint_names)
            ],
            digits=4,
        )
    )
    click.echo("\nq = [" + ", ".join(f"{v:.6f}" for v in result.q) + "]")
    crit = "+".join(arm.joint_names[j] for j in ft.critical_subset)
    click.echo(
        f"\n{objective} {result.value:.6f} (confirmed from scratch: "
        f"{result.confirmed_value:.6f}); worst case {float(ft.worst_case):.6f}, index "
        f"{float(ft.index):.6f}, ideal {ft.ideal:.6f}, efficiency {float(ft.efficiency):.4f}; "
        f"critical: {crit}"
    )
    active = ", ".join("+".join(arm.joint_names[j] for j in a) for a in c.active)
    click.echo(
        f"converged: {c.message} (status {c.status}, {c.iterations} iterations); constraint "
        f"residual {c.constraint_residual:.1e}, optimality residual {c.optimality_residual:.1e}; "
        f"active: {active}"
    )
    click.echo(f"{c.samples} samples, {c.local_runs} local searches, {result.seconds:.2f} s")
    if result.tip_error is not None:
        parts = [f"{result.tip_error[0]:.2e} m"]
        if len(result.tip_error) > 1:
            parts.append(f"{result.tip_error[1]:.2e} rad")
        click.echo("tip error at the result: " + ", ".join(parts))
    if path is not None:
        click.echo(f"wrote {path}")


@click.command("compare", context_settings=CONTEXT)
@robot_options
@pose_options(best="the most fault-tolerant pose ftarm optimize finds within --budget")
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(min=0),
    help="Seed of the search (best).",
)
@click.option(
    "--budget",
    default=3.0,
    show_default=True,
    type=float,
    help="Budget of the search for --pose best [s].",
)
@click.option("--out", type=click.Path(file_okay=False), help="Folder for the PNG figure.")
@click.option("--force", is_flag=True, help="Replace existing output files.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def compare_cmd(
    ref: RobotRef,
    pose_name: str | None,
    q_text: str | None,
    allow_outside_limits: bool,
    seed: int,
    budget: float,
    out: str | None,
    force: bool,
    as_json: bool,
) -> None:
    """Compare ROBOT at a pose with the ideal fault-tolerant designs of the Givens algorithm.

    Reports the index against the ideal sqrt((n-m)/n), each joint's f_sigma_m / sigma_1 against
    that line and its R_i against m/n; then runs the Givens algorithm from the arm's own V^T and
    gives, per joint, the angle and norm ratio between the arm's normalised Jacobian column and
    its ideal counterpart (ratio above 1: the joint carries too much).
    """
    from ftarm.compare import compare_with_ideal
    from ftarm.files import check_writable, prepare_folder

    arm = load_robot(ref)
    png = None
    if out is not None:
        png = check_writable(prepare_folder(out) / f"{arm.name}_compare.png", force=force)
    if pose_name == "best":
        if q_text is not None:
            raise click.UsageError("give --pose or --q, not both")
        q = _search(arm, "worst-case", 1, None, seed, budget, 10_000).q
        label = "its best pose"
    else:
        q, label = resolve_q(arm, pose_name, q_text, allow_outside_limits)
    comp = compare_with_ideal(arm, q, within_limits=not allow_outside_limits)
    if png is not None:
        from ftarm.plots import comparison_figure

        comparison_figure(comp, png, force=force)
    payload = comp.to_dict()
    if png is not None:
        payload["figure"] = str(png)
    if as_json:
        emit_json(payload)
        return
    ft = comp.measures
    click.echo(
        f"{arm.name} at {label} against the ideal design, task {arm.task.name} (m = {arm.m}), "
        f"n = {arm.n}\n"
    )
    rows = [
        [
            name,
            comp.locked_ratio[i],
            ft.range_share[i],
            math.degrees(comp.column_angle[i]),
            comp.norm_ratio[i],
        ]
        for i, name in enumerate(arm.joint_names)
    ]
    click.echo(
        format_table(
            ["joint", "f_sigma_m / sigma_1", "R_i", "angle to ideal [deg]", "norm ratio"],
            rows,
            digits=4,
        )
    )
    click.echo(
        f"\nideal f_sigma_m / sigma_1 = {ft.ideal:.4f} for every joint, ideal R_i = m/n = "
        f"{comp.target_share:.4f}; index {float(ft.index):.4f}, efficiency "
        f"{float(ft.efficiency):.4f}"
    )
    click.echo(
        f"nearest ideal design: Givens from the arm's V^T, {comp.design.sweeps} sweeps, "
        f"{comp.design.rotations} rotations"
    )
    if png is not None:
        click.echo(f"wrote {png}")


def _committed_page(page: Any) -> str:
    """The text of the atlas page to check ("" when there is none yet)."""
    from ftarm.exceptions import InvalidInputError
    from ftarm.files import read_input

    if not page.exists() and not page.is_symlink():
        return ""
    data = read_input(page, "atlas page", max_bytes=16 * 2**20)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise InvalidInputError(
            f"{page} is not UTF-8 text, so ftarm did not write it; regenerate it with "
            "'ftarm atlas --force'"
        ) from None


@click.command("atlas", context_settings=CONTEXT)
@click.option(
    "--out",
    default="docs",
    show_default=True,
    type=click.Path(file_okay=False),
    help="Folder for atlas.md and atlas.json.",
)
@click.option("--robots", "names", help="Comma-separated registry arms (default: all).")
@click.option(
    "--check",
    is_flag=True,
    help="Recompute and fail (exit 1) if OUT/atlas.md is stale; write nothing.",
)
@click.option("--force", is_flag=True, help="Replace an existing atlas.md and atlas.json.")
@executor_options
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def atlas_cmd(
    out: str, names: str | None, check: bool, force: bool, placement: Placement, as_json: bool
) -> None:
    """Audit and search every registry arm in each task that makes sense for it.

    Writes a markdown table (ideal, best worst case and its pose, best index, efficiency,
    critical joint, workspace median) that anyone can regenerate: all runs are seeded.
    """
    from pathlib import Path

    from ftarm import atlas
    from ftarm.files import atomic_write, check_writable, dumps, prepare_folder
    from ftarm.registry import get_spec

    chosen = _split(names)
    for name in chosen or ():
        get_spec(name)
    folder = Path(out)
    page = folder / "atlas.md"
    committed = _committed_page(page) if check else ""  # a bad page is refused before work
    if not check:
        prepare_folder(folder)
        for name in ("atlas.md", "atlas.json"):
            check_writable(folder / name, force=force)
    compile_kernels_once()
    with open_placement(placement) as executor:
        rows = atlas.atlas_rows(
            chosen, progress=lambda s: click.echo(f"atlas: {s}", err=True), executor=executor
        )
    note = executor.summary()
    if note is not None:
        click.echo(note, err=True)
    summary = atlas.best_pose_summary(rows)
    if check:
        missing = atlas.stale_lines(committed, rows)
        if as_json:
            emit_json({**summary, "stale": missing, "file": str(page)})
        if missing:
            if not as_json:
                click.echo(
                    f"{page} is stale: {len(missing)} line(s) differ, first:\n  {missing[0]}"
                )
            raise click.exceptions.Exit(1)
        if not as_json:
            click.echo(f"{page} is up to date ({len(rows)} rows)")
        return
    md = atomic_write(folder / "atlas.md", atlas.render(rows), force=force)
    js = atomic_write(folder / "atlas.json", dumps(summary) + "\n", force=force)
    if as_json:
        emit_json({**summary, "markdown": str(md), "file": str(js)})
        return
    click.echo(f"wrote {md} and {js} ({len(rows)} rows)")
