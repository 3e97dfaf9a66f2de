"""The commands that search poses: ``ftarm optimize``, ``ftarm compare`` and ``ftarm atlas``."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import click

from ftarm.cli.options import (
    CONTEXT,
    Placement,
    RobotRef,
    _floats,
    _progress,
    _split,
    cell_notes,
    compile_kernels_once,
    constraint_options,
    echo_near_structure,
    echo_structure,
    emit_json,
    executor_options,
    joint_unit,
    joint_units,
    load_robot,
    make_constraints,
    next_step,
    offset_note,
    open_placement,
    physical_line,
    pose_options,
    q_line,
    resolve_pose,
    robot_options,
    search_options,
    start_compiling,
)
from ftarm.defaults import DEFAULT_EFFORT, NOT_CHECKED
from ftarm.io.report import format_table


def _search(
    arm: Any,
    objective: str,
    failures: int,
    target: str | None,
    seed: int,
    effort: float,
    max_subsets: int,
    constraints: Any = None,
) -> Any:
    from ftarm.search.optimize import check_search, optimize_pose, search_needed

    target_values = None if target is None else _floats(target, "--target")
    check_search(
        arm,
        objective=objective,
        failures=failures,
        effort=effort,
        target=target_values,
        max_subsets=max_subsets,
    )
    if target_values is not None or search_needed(arm, objective, failures):
        compile_kernels_once()  # an answer without a search needs no kernels
    bars: dict[str, Any] = {}
    seen: dict[str, int] = {}
    began = [time.perf_counter()]  # when the stage under way began

    def progress(stage: str, done: int, total: int) -> None:
        if stage not in bars:
            label = f"{arm.name}: {'global samples' if stage == 'global' else 'local searches'}"
            bars[stage] = _progress(total, label, began[0])
            bars[stage].__enter__()
            seen[stage] = 0
        bars[stage].update(done - seen[stage])
        seen[stage] = done
        if done >= total:
            bars[stage].__exit__(None, None, None)
            began[0] = time.perf_counter()

    return optimize_pose(
        arm,
        objective=objective,
        failures=failures,
        target=target_values,
        seed=seed,
        effort=effort,
        max_subsets=max_subsets,
        constraints=constraints,
        progress=progress,
    )


@click.command("optimize", context_settings=CONTEXT)
@robot_options
@search_options
@constraint_options
@click.option("--out", type=click.Path(file_okay=False), help="Folder for the result JSON.")
@click.option("--force", is_flag=True, help="Replace existing output files.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def optimize_cmd(
    ref: RobotRef,
    objective: str,
    failures: int,
    target: str | None,
    seed: int,
    effort: float,
    max_subsets: int,
    cell_file: str | None,
    no_cell: bool,
    srdf: str | None,
    clearance: float,
    limit_margin: float | None,
    no_collisions: bool,
    out: str | None,
    force: bool,
    as_json: bool,
) -> None:
    """Find the pose of ROBOT that best survives its worst joint failure.

    Only poses a real cell can use count: every pair of the arm's links (minus the SRDF's
    disabled pairs) and every link and obstacle of the cell at least --clearance apart, every
    joint --limit-margin inside its limits. Quasi-random global sampling within the limits keeps
    the clear seeds; local refinement in epigraph form (maximise t subject to f_sigma_m(q) >= t
    for every joint f, and the clearances) uses analytic gradients. The result is re-checked
    on the exact collision meshes. Deterministic for a seed and effort; the seconds taken are
    reported.
    """
    from ftarm.io.files import atomic_write, check_writable, dumps, prepare_folder
    from ftarm.search.optimize import NO_SEARCH

    start_compiling()  # while the arm and its cell load (ended unused if no search is needed)
    constraints = make_constraints(cell_file, no_cell, srdf, clearance, limit_margin, no_collisions)
    arm = load_robot(ref)
    from ftarm.cell.constraints import resolve

    resolve(arm, constraints)  # a bad SRDF, cell or margin fails before anything is written
    path = None
    if out is not None:
        path = check_writable(prepare_folder(out) / f"{arm.name}_best_pose.json", force=force)
    result = _search(arm, objective, failures, target, seed, effort, max_subsets, constraints)
    payload = result.to_dict()
    if path is not None:
        atomic_write(path, dumps(payload) + "\n", force=force)
        payload["file"] = str(path)
    if as_json:
        emit_json(payload)
        return
    c = result.convergence
    ft = result.measures
    if c.status == NO_SEARCH:
        click.echo(
            f"{arm.name}: {objective} with {failures} locked joint(s), task {arm.task.name} "
            f"(m = {arm.m}), n = {arm.n}: 0 at every pose, so no search was run"
        )
        click.echo(c.message.removeprefix("no search: "))
        click.echo(q_line(arm, result.q, 6) + " (any pose does as well)")
        click.echo(next_step(arm.task.name))
        _echo_cell_and_tip(result, path, joint_units(arm))
        return
    click.echo(
        f"{arm.name}: best pose for {objective} with {failures} locked joint(s), task "
        f"{arm.task.name} (m = {arm.m}), n = {arm.n}, L = {arm.length} m, seed {seed}, "
        f"effort {effort:g} ({result.seconds:.1f} s)\n"
    )
    click.echo(
        format_table(
            ["joint", "q", "lower", "upper", "unit"],
            [
                [name, result.q[i], arm.kin.lower[i], arm.kin.upper[i], joint_unit(arm, i)]
                for i, name in enumerate(arm.joint_names)
            ],
            digits=4,
        )
    )
    click.echo("\n" + q_line(arm, result.q, 6))
    click.echo("\n" + _value_line(arm, objective, result))
    click.echo(physical_line(arm, float(ft.worst_case)))
    capped = (
        offset_note(arm, result.q, failures, max_subsets) if objective == "worst-case" else None
    )
    if capped is not None:
        click.echo(capped)
    active = ", ".join("+".join(arm.joint_names[j] for j in a) for a in c.active)
    verdict = "converged" if c.status == 0 else "did not converge"
    click.echo(
        f"{verdict}: {c.message} (status {c.status}, {c.iterations} iterations); constraint "
        f"residual {c.constraint_residual:.1e}, optimality residual {c.optimality_residual:.1e}; "
        f"active: {active}"
    )
    click.echo(f"{c.samples} samples, {c.local_runs} local searches, {result.seconds:.2f} s")
    if result.structure is not None and result.structure.nearly and failures == 1:
        echo_near_structure(result.structure)
    _echo_cell_and_tip(result, path, joint_units(arm))


def _value_line(arm: Any, objective: str, result: Any) -> str:
    """The objective's value, its confirmation, the measures and the critical joints."""
    ft = result.measures
    crit = "+".join(arm.joint_names[j] for j in result.critical)
    locked = "+".join(arm.joint_names[j] for j in ft.critical_subset)
    own = "" if result.objective == "worst-case" else f" (critical for the worst case: {locked})"
    return (
        f"{objective} {result.value:.6f}{_unit(result.unit)} (confirmed from scratch: "
        f"{result.confirmed_value:.6f}); worst case {float(ft.worst_case):.6f}, index "
        f"{float(ft.index):.6f}, ideal {ft.ideal:.6f}, efficiency {float(ft.efficiency):.4f}; "
        f"critical: {crit}{own}"
    )


def _unit(unit: str) -> str:
    """`` m/s`` after a value with a unit, nothing after a unitless one."""
    return "" if unit == "unitless" else f" {unit}"


def _echo_cell_and_tip(result: Any, path: Path | None, units: str) -> None:
    """The cell's lines (joint values in ``units``), the tip error (with a target) and the file
    written, if any."""
    for line in cell_lines(result.cell, units):
        click.echo(line)
    if result.tip_error is not None:
        parts = [f"{result.tip_error[0]:.2e} m"]
        if len(result.tip_error) > 1:
            parts.append(f"{result.tip_error[1]:.2e} rad")
        click.echo("tip error at the result: " + ", ".join(parts))
    if path is not None:
        click.echo(f"wrote {path}")


def cell_lines(cell: dict[str, Any], units: str = "rad or m") -> list[str]:
    """What a result says about its cell: the closest pair, the margins, the tip, the check."""
    info = cell["constraints"]
    check = cell["clearance_check"]
    lines = []
    if info["collisions"] == NOT_CHECKED:
        lines.extend(cell_notes(info))
    elif cell["min_distance"] is None:
        lines.append("clearance: no pair of links or obstacles to test")
    else:
        a, b = cell["closest_pair"]
        verdict = "clear" if check["clear"] else "NOT clear"
        lines.append(
            f"clearance {cell['min_distance'] * 1e3:.1f} mm between {a} and {b} (exact meshes; "
            f"convex hulls {check['hull_min_distance'] * 1e3:.1f} mm): {verdict} of "
            f"{check['clearance'] * 1e3:g} mm"
        )
        source = {
            "inferred": "no SRDF: adjacent links and pairs touching at every one of 2048 sampled "
            "poses are disabled (MoveIt's rule; pass --srdf FILE)",
            "all": "every pair",
            "none": "none",
        }.get(info["pair_source"], "")
        if info["pair_source"] == "srdf":
            source = f"the SRDF {Path(info['srdf']).name}"
        obstacles = (
            ", ".join(f"{o['name']} ({o['type']})" for o in info["cell"]["obstacles"])
            or "no obstacles"
        )
        lines.append(
            f"tested {info['self_pairs']} self pairs ({source}) and {info['cell_pairs']} pairs "
            f"with the cell ({info['cell']['source']}: {obstacles})"
        )
        if info.get("tool"):
            lines.append(f"tool: {info['tool']}")
        lines.extend(cell_notes(info))
    if info["collisions"] is False:
        lines.append("collisions were not constraints of this search (--no-collisions)")
    margin = cell["limit_margin"]
    if margin is not None:
        lines.append(f"smallest joint margin {margin:.4f} {units}")
    x, y, z = cell["tip_position"]
    lines.append(f"tip at [{x:.4f}, {y:.4f}, {z:.4f}] m (base frame)")
    return lines


@click.command("compare", context_settings=CONTEXT)
@robot_options
@pose_options(best="the most fault-tolerant pose ftarm optimize finds with --effort")
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(min=0),
    help="Seed of the search (best).",
)
@click.option(
    "--effort",
    default=DEFAULT_EFFORT,
    show_default=True,
    type=float,
    help="Work of the search for --pose best (unitless; see ftarm optimize --help).",
)
@click.option("--out", type=click.Path(file_okay=False), help="Folder for the PNG figure.")
@click.option("--force", is_flag=True, help="Replace existing output files.")
@click.option(
    "--synthesize",
    "with_synthesis",
    is_flag=True,
    help="Also synthesise an arm with the same task and number of joints (ftarm synthesize) "
    "and give its efficiency at its nominal pose beside this arm's.",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def compare_cmd(
    ref: RobotRef,
    pose_name: str | None,
    q_text: str | None,
    allow_outside_limits: bool,
    seed: int,
    effort: float,
    out: str | None,
    force: bool,
    with_synthesis: bool,
    as_json: bool,
) -> None:
    """Compare ROBOT at a pose with the nearest ideal fault-tolerant design.

    The arm's normalised Jacobian N = (J J^T)^(-1/2) J is the arm with every singular value
    set to 1. The ideal designs W have orthonormal rows and every column of squared norm m/n
    (the optimal fault-tolerant configurations, worst case sqrt((n-m)/n)). The nearest ideal
    design is the W that minimises the Frobenius distance ||N - W||; a column's sign does not
    matter, since flipping it gives another ideal design. Reports that distance, each joint's
    f_sigma_m / sigma_1 against the ideal and its R_i against m/n, and per joint the angle and
    norm ratio between the arm's column and the design's (ratio above 1: the joint carries too
    much). The Givens design from the arm's own V^T (the paper's algorithm) is given beside it.
    """
    from ftarm.audit.compare import compare_with_ideal
    from ftarm.io.files import check_writable, prepare_folder

    arm = load_robot(ref)
    if with_synthesis:
        from ftarm.synthesis.builder import check_like

        check_like(arm)  # fail before any work
    png = None
    if out is not None:
        png = check_writable(prepare_folder(out) / f"{arm.name}_compare.png", force=force)
    q, label = resolve_pose(arm, pose_name, q_text, allow_outside_limits, effort=effort, seed=seed)
    comp = compare_with_ideal(arm, q, within_limits=not allow_outside_limits)
    if png is not None:
        from ftarm.audit.figures import comparison_figure

        comparison_figure(comp, png, force=force)
    payload = comp.to_dict()
    if png is not None:
        payload["figure"] = str(png)
    peer = None
    if with_synthesis:
        from ftarm.synthesis.builder import synthesize_like

        peer = synthesize_like(arm, seed=seed)
        payload["synthesized"] = peer.summary()
    if as_json:
        emit_json(payload)
        return
    ft = comp.measures
    click.echo(
        f"{arm.name} at {label} against the nearest ideal design, task {arm.task.name} "
        f"(m = {arm.m}), n = {arm.n}\n"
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
        f"distance to the nearest ideal design ||N - W|| = {comp.distance:.4f} (found from the "
        f"{comp.design.start} start); the Givens design from the arm's V^T is at "
        f"{comp.givens_distance:.4f}"
    )
    for note in comp.notes:
        click.echo(f"note: {note}")
    echo_structure(comp.structure)
    if peer is not None:
        reached = "the optimum" if peer.attainable else "the best revolute joints can reach"
        click.echo(
            f"synthesised {peer.n}-joint arm for the {peer.task} task: efficiency "
            f"{peer.efficiency:.4f} at its nominal pose ({reached}), index "
            f"{float(peer.measures.index):.4f}, against {float(ft.efficiency):.4f} for "
            f"{arm.name} here; build it with: {peer.command}"
        )
    if png is not None:
        click.echo(f"wrote {png}")


def _committed_page(page: Any) -> str:
    """The text of the atlas page to check ("" when there is none yet)."""
    from ftarm.exceptions import InvalidInputError
    from ftarm.io.files import read_input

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


def _chosen_robots(names: str | None) -> list[str] | None:
    """The arms of ``--robots`` (``None``: all), each checked to be in the registry.

    Raises:
        click.BadParameter: for a list that names no arm ('' or ','): an empty atlas is none.
    """
    from ftarm.arm.registry import get_spec

    chosen = _split(names)
    if names is not None and not chosen:
        raise click.BadParameter(
            f"names no arm, got {names!r}; give registry arms, or leave --robots out for all",
            param_hint="--robots",
        )
    for name in chosen or ():
        get_spec(name)
    return chosen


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

    from ftarm.audit import atlas
    from ftarm.io.files import atomic_write, check_writable, dumps, prepare_folder

    chosen = _chosen_robots(names)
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
    synthesized = None  # the synthesised arms belong to the whole atlas only
    if chosen is None:
        synthesized = atlas.synthesized_rows(lambda s: click.echo(f"atlas: {s}", err=True))
    summary = atlas.best_pose_summary(rows, synthesized)
    if check:
        missing = atlas.stale_lines(committed, rows, synthesized)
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
    md = atomic_write(folder / "atlas.md", atlas.render(rows, synthesized), force=force)
    js = atomic_write(folder / "atlas.json", dumps(summary) + "\n", force=force)
    if as_json:
        emit_json({**summary, "markdown": str(md), "file": str(js)})
        return
    click.echo(f"wrote {md} and {js} ({len(rows)} rows)")
