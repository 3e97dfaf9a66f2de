"""``ftarm limits``: artificial joint limits that keep the task reachable after a joint locks."""

from __future__ import annotations

import time
from typing import Any

import click

from ftarm.cli.caps import (
    ANGLES,
    BISECTIONS,
    EVALUATIONS,
    SEARCH_ANGLES,
    SEARCH_BISECTIONS,
    SEARCH_STARTS,
    STARTS,
    capped,
)
from ftarm.cli.failure_probability import (
    failure_probability_option,
    parse_pairs,
    parse_probabilities,
)
from ftarm.cli.limits_spatial import tool_identity
from ftarm.cli.options import (
    CONTEXT,
    RobotRef,
    constraint_options,
    emit_json,
    load_robot,
    make_constraints,
    robot_argv,
    robot_options,
)
from ftarm.defaults import DEFAULT_REACH_STARTS
from ftarm.io.report import format_table


def parse_fixed(values: tuple[str, ...], option: str = "--fix") -> dict[str, tuple[float, float]]:
    """``("joint1=-1:1", ...)`` as ``{"joint1": (-1.0, 1.0)}``."""
    out = {}
    for name, text in parse_pairs(values, option, "JOINT=LO:HI").items():
        lo, colon, hi = text.partition(":")
        try:
            if not colon:
                raise ValueError
            out[name] = (float(lo), float(hi))
        except ValueError:
            raise click.BadParameter(
                f"expected JOINT=LO:HI (numbers in rad), got {name}={text}",
                param_hint=f"'{option}'",
            ) from None
    return out


@click.command("limits", context_settings=CONTEXT)
@robot_options
@click.option(
    "--region",
    help="Targets on a grid: x0:x1,y0:y1 [m] (a spatial arm: x0:x1,y0:y1,z0:z1), cells from "
    "its lower corner.",
)
@click.option(
    "--cube-size",
    "cube_size",
    type=float,
    help="Side of a --region square or cube [m]; the targets are their centres (default: "
    "0.01 for a planar arm, 0.05 for a spatial one).",
)
@click.option(
    "--targets",
    "targets_path",
    type=click.Path(dir_okay=False),
    help="Targets CSV with x,y columns [m] (a spatial arm: x,y,z), one target a line (then "
    "sizes are counts).",
)
@click.option(
    "--objective",
    type=click.Choice(["area", "probability"]),
    default="area",
    show_default=True,
    help="Maximise the failure-tolerant workspace, or the mean probability of completion.",
)
@failure_probability_option("Probability that JOINT fails during the task (repeatable; default 0).")
@click.option(
    "--failures",
    type=click.IntRange(1, 2),
    default=1,
    show_default=True,
    help="Failures at once counted as survivable; with 2 the probabilities may sum past 1 (two "
    "locks leave a planar 3R one joint for two rows: they add nothing).",
)
@click.option(
    "--fix",
    multiple=True,
    metavar="JOINT=LO:HI",
    help="Keep JOINT's artificial range at LO:HI [rad] instead of searching it (repeatable).",
)
@click.option(
    "--lock-range",
    "lock_range",
    multiple=True,
    hidden=True,
    help="reach's option: refused with the options that do its work here (--fix, --start).",
)
@click.option(
    "--start",
    "start",
    multiple=True,
    metavar="JOINT=LO:HI",
    help="Spatial arms: a range [rad] of a box the search also starts from, the other joints "
    "at their limits (repeatable; e.g. a narrowed elbow).",
)
@click.option(
    "--angles",
    default=12,
    show_default=True,
    type=int,
    help="Spatial arms: lock angles per joint of the verdict's reach sweep (ftarm reach's).",
)
@click.option(
    "--bisections",
    default=5,
    show_default=True,
    type=int,
    help="Spatial arms: bisections of the verdict's reach sweep.",
)
@click.option(
    "--starts",
    default=DEFAULT_REACH_STARTS,
    show_default=True,
    type=int,
    help="Spatial arms: Sobol starts of the verdict's reach sweep.",
)
@click.option(
    "--search-angles",
    default=6,
    show_default=True,
    type=int,
    help="Spatial arms: lock angles per joint of the search's cheaper sweeps.",
)
@click.option(
    "--search-bisections",
    default=3,
    show_default=True,
    type=int,
    help="Spatial arms: bisections of the search's sweeps.",
)
@click.option(
    "--search-starts",
    default=8,
    show_default=True,
    type=int,
    help="Spatial arms: Sobol starts of the search's sweeps and healthy tests.",
)
@click.option(
    "--evaluations",
    default=120,
    show_default=True,
    type=int,
    help="Spatial arms: boxes the coordinate search scores in each round.",
)
@click.option(
    "--rounds",
    default=2,
    show_default=True,
    type=click.IntRange(1, 20),
    help="Spatial arms: confirmation sweeps, each followed by a new search.",
)
@capped(ANGLES, BISECTIONS, STARTS, SEARCH_ANGLES, SEARCH_BISECTIONS, SEARCH_STARTS, EVALUATIONS)
@click.option(
    "--samples", default=400, show_default=True, type=click.IntRange(min=1), help="Random boxes."
)
@click.option(
    "--polish",
    default=6,
    show_default=True,
    type=click.IntRange(min=1),
    help="Best random boxes the search improves.",
)
@click.option(
    "--method",
    type=click.Choice(["hybrid", "nelder-mead", "coordinate", "random"]),
    default="coordinate",
    show_default=True,
    help="The search: a coordinate search, or Nelder-Mead then one (hybrid), Nelder-Mead "
    "alone, or the best random box (scripts/bench/bench_limits.py compares them).",
)
@click.option(
    "--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Seed of the boxes."
)
@click.option(
    "--max-cells",
    type=int,
    help="Refuse a region of more cells, or a targets file of more rows, than this (default: "
    "200,000 for a planar arm, 20,000 for a spatial one).",
)
@constraint_options
@click.option(
    "--out", type=click.Path(file_okay=False), help="Folder for the JSON, the CSV and the figure."
)
@click.option("--force", is_flag=True, help="Replace existing output files.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def limits_cmd(
    ref: RobotRef,
    region: str | None,
    cube_size: float,
    targets_path: str | None,
    objective: str,
    failure_probability: tuple[str, ...],
    failures: int,
    fix: tuple[str, ...],
    lock_range: tuple[str, ...],
    start: tuple[str, ...],
    angles: int,
    bisections: int,
    starts: int,
    search_angles: int,
    search_bisections: int,
    search_starts: int,
    evaluations: int,
    rounds: int,
    samples: int,
    polish: int,
    method: str,
    seed: int,
    max_cells: int | None,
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
    """Artificial joint limits for ROBOT that keep its task reachable whichever joint locks.

    Before a failure the arm works inside the artificial box; a joint may lock anywhere in its
    artificial range, and the other joints then use their full limits. The failure-tolerant
    workspace (FTW) is the set of targets reachable inside the box that stay reachable for every
    joint locked at every angle of its range (docs/theory.md §10). With --objective probability
    the box maximises the mean probability of finishing, each joint failing with its
    --failure-probability and locking at an angle uniform over its range (for a spatial arm
    the search scores it from the stranding intervals its sweeps found, and the verdict's sweep
    gives the values reported, as ftarm reach --failure-probability would). Planar 3R arms are
    evaluated exactly (closed-form post-failure tests); the search is derivative-free (the best
    random boxes, each improved by a coordinate search). Spatial arms are judged by reach
    sweeps (the cell, clearance and margins as in ftarm reach): a survey at the --search-*
    effort, a coordinate search over the bounds, confirmation sweeps, and a verdict that is a
    reach sweep with the designed ranges at the full effort (--angles, --bisections, --starts),
    the healthy arm inside them; the output gives the ftarm reach command that repeats it.
    """
    if lock_range:
        raise click.UsageError(
            "limits designs the lock ranges (the artificial limits) that reach's --lock-range "
            "gives: keep one as given with --fix JOINT=LO:HI, or start the search from one "
            "with --start JOINT=LO:HI"
        )
    if (region is None) == (targets_path is None):
        raise click.UsageError("give the targets with one of --region or --targets")
    if force and out is None:
        raise click.UsageError("--force goes with --out")
    probabilities = parse_probabilities(failure_probability)
    fixed = parse_fixed(fix)
    from ftarm.failure.completion import check_probabilities
    from ftarm.failure.limits import check_fixed, design_limits

    constraints = make_constraints(cell_file, no_cell, srdf, clearance, limit_margin, no_collisions)
    arm = load_robot(ref)
    chain = _planar(arm)
    _refuse_the_other_kinds_options(chain is None, arm.n)
    if chain is None:
        from ftarm.cli.limits_spatial import SpatialOptions

        cell_argv = _cell_argv(cell_file, no_cell, srdf, clearance, limit_margin, no_collisions)
        cell_argv += tuple(a for v in failure_probability for a in ("--failure-probability", v))
        options = SpatialOptions(
            region,
            0.05 if cube_size is None else cube_size,
            targets_path,
            20_000 if max_cells is None else max_cells,
            fixed,
            parse_fixed(start, "--start"),
            angles,
            bisections,
            starts,
            search_angles,
            search_bisections,
            search_starts,
            rounds,
            evaluations,
            seed,
            constraints,
            cell_argv,
            tuple(robot_argv(ref)),
        )
        _spatial(arm, ref, options, objective, failure_probability, out, force, as_json)
        return
    cube_size = 0.01 if cube_size is None else cube_size
    max_cells = 200_000 if max_cells is None else max_cells
    if tuple(arm.task.row_names) != ("x", "y"):
        raise click.UsageError(
            f"ftarm limits designs planar arms in the x,y task (the task is {arm.task.name}); "
            "give --task planar"
        )
    check_fixed(chain, fixed)
    p = check_probabilities(probabilities, chain.names, failures=failures)
    targets, cell = _targets(chain, region, cube_size, targets_path, max_cells)
    paths = _output_paths(arm.name, out, force)
    began = time.perf_counter()
    design = design_limits(
        chain,
        targets,
        cell=cell,
        objective=objective,  # type: ignore[arg-type]
        probabilities=p,
        fixed=fixed,
        samples=samples,
        polish=polish,
        seed=seed,
        method=method,  # type: ignore[arg-type]
    )
    payload = _payload(arm, design, p, time.perf_counter() - began, failures)
    payload["method"] = method
    if paths is not None:
        payload.update(_write(targets, design, payload, paths, force))
    if as_json:
        emit_json(payload)
        return
    _print(payload)


#: Options only one kind of arm's design uses (the parameter names, then the option).
SPATIAL_ONLY = {
    "start": "--start",
    "angles": "--angles",
    "bisections": "--bisections",
    "starts": "--starts",
    "search_angles": "--search-angles",
    "search_bisections": "--search-bisections",
    "search_starts": "--search-starts",
    "evaluations": "--evaluations",
    "rounds": "--rounds",
}
#: The collision checks a spatial arm's reach sweeps make and a planar 3R's exact design does
#: not (--no-cell and --no-collisions ask for nothing it does, so they pass).
COLLISION_OPTIONS = {
    "cell_file": "--cell",
    "srdf": "--srdf",
    "clearance": "--clearance",
    "limit_margin": "--limit-margin",
}
PLANAR_ONLY = {
    "samples": "--samples",
    "polish": "--polish",
    "method": "--method",
    "failures": "--failures",
}


def _refuse_the_other_kinds_options(spatial: bool, n: int) -> None:
    """A usage error for an option given on the command line that this kind of arm's design
    would ignore (a planar 3R's random boxes, a spatial arm's reach sweeps)."""
    from click.core import ParameterSource

    ctx = click.get_current_context()
    given = [
        option
        for name, option in (PLANAR_ONLY if spatial else SPATIAL_ONLY).items()
        if ctx.get_parameter_source(name)
        in (ParameterSource.COMMANDLINE, ParameterSource.ENVIRONMENT)
    ]
    checks = [
        option
        for name, option in COLLISION_OPTIONS.items()
        if not spatial
        and ctx.get_parameter_source(name)
        in (ParameterSource.COMMANDLINE, ParameterSource.ENVIRONMENT)
    ]
    if checks:
        raise click.UsageError(
            f"{', '.join(checks)} set the collision checks of a spatial arm's design; a planar "
            "3R's design is exact and uses no collision model, the joint limits as they are"
        )
    if not given:
        return
    if spatial:
        raise click.UsageError(
            f"{', '.join(given)} set the exact search of a planar 3R arm; this arm has {n} "
            "joints and its design is judged by reach sweeps (see --search-starts, --starts)"
        )
    raise click.UsageError(
        f"{', '.join(given)} set the reach sweeps of a spatial arm's design; a planar 3R's "
        "search is exact and starts from --samples random boxes"
    )


def _planar(arm: Any) -> Any:
    """The arm's planar 3R chain, or ``None`` for a spatial arm."""
    from ftarm.exceptions import InvalidInputError
    from ftarm.failure.tolerant_workspace import planar_chain

    try:
        return planar_chain(arm)
    except InvalidInputError:
        return None


def _cell_argv(
    cell_file: str | None,
    no_cell: bool,
    srdf: str | None,
    clearance: float,
    limit_margin: float | None,
    no_collisions: bool,
) -> tuple[str, ...]:
    """The cell options given, as ``ftarm reach`` takes them."""
    argv: list[str] = []
    if cell_file is not None:
        argv += ["--cell", cell_file]
    if no_cell:
        argv.append("--no-cell")
    if srdf is not None:
        argv += ["--srdf", srdf]
    from ftarm.defaults import DEFAULT_CLEARANCE

    if clearance != DEFAULT_CLEARANCE:
        argv += ["--clearance", repr(clearance)]
    if limit_margin is not None:
        argv += ["--limit-margin", repr(limit_margin)]
    if no_collisions:
        argv.append("--no-collisions")
    return tuple(argv)


def _spatial(
    arm: Any,
    ref: RobotRef,
    o: Any,
    objective: str,
    failure_probability: tuple[str, ...],
    out: str | None,
    force: bool,
    as_json: bool,
) -> None:
    """``ftarm limits`` for a spatial arm: checks before any work, the design, the outputs."""
    from ftarm.cell.constraints import resolve
    from ftarm.cli.failure_probability import checked_probabilities
    from ftarm.cli.limits_spatial import (
        print_spatial,
        spatial_payload,
        spatial_targets,
        write_spatial,
    )
    from ftarm.cli.options import compile_kernels_once
    from ftarm.failure.reach import ReachSettings, lock_ranges
    from ftarm.failure.spatial_limits import design_spatial_limits

    arm, targets, grid = spatial_targets(arm, ref, o)
    lock_ranges(arm, o.fixed)  # bad ranges, margins and cells are refused before any work
    lock_ranges(arm, o.start)
    resolve(arm, o.constraints)
    p = checked_probabilities(failure_probability, arm.joint_names)
    if objective == "probability" and p is None:  # as for a planar arm: every joint 0
        p = (0.0,) * arm.n
    paths = _output_paths(arm.name, out, force)
    from ftarm.cli.reach import _ik_settings

    ik = _ik_settings(1e-4, 1e-3)  # ftarm reach's defaults, so its command repeats the verdict
    search = ReachSettings(o.search_angles, o.search_bisections, o.search_starts, o.seed, ik)
    final = ReachSettings(o.angles, o.bisections, o.starts, o.seed, ik)
    compile_kernels_once()
    design = design_spatial_limits(
        arm,
        targets,
        grid=grid,
        fixed=o.fixed,
        start=o.start,
        constraints=o.constraints,
        search=search,
        final=final,
        rounds=o.rounds,
        evaluations=o.evaluations,
        objective=objective,  # type: ignore[arg-type]
        probabilities=p,
        progress=lambda line: click.echo(f"ftarm: {line}", err=True),
    )
    payload = spatial_payload(arm, design, o, p)
    values = payload.pop("_probabilities", None)
    if paths is not None:
        payload.update(write_spatial(design, payload, values, paths, force))
    if as_json:
        emit_json(payload)
        return
    print_spatial(payload, design.result.strands_most)


def _targets(
    chain: Any, region: str | None, size: float, path: str | None, max_cells: int
) -> tuple[Any, float]:
    """The targets ``(N, 2)`` and the area [m²] each stands for (0 for a file)."""
    import numpy as np

    from ftarm.exceptions import InvalidInputError

    if path is not None:
        from ftarm.failure.targets import read_targets

        values, _ = read_targets(path, ("x", "y"))
        if len(values) > max_cells:
            raise click.UsageError(
                f"the targets file {path} has {len(values)} targets, over the cap of "
                f"{max_cells}; raise --max-cells or give fewer targets"
            )
        return values, 0.0
    from ftarm.workmap.grid import Grid, parse_region

    assert region is not None
    grid = Grid.over(parse_region(region, dims=(2,)), size, max_cells=max_cells)
    centres = grid.centres()
    near = np.hypot(*(centres - np.asarray(chain.base)).T) <= chain.reach + size
    if not near.any():
        raise InvalidInputError(
            f"the region {region} holds no target within the arm's reach ({chain.reach:.4g} m "
            "from its base); give a region that meets it",
            parameter="region",
        )
    return centres, size * size


def _output_paths(name: str, out: str | None, force: bool) -> dict[str, Any] | None:
    if out is None:
        return None
    from ftarm.io.files import output_paths

    names = {
        "csv": f"{name}_limits.csv",
        "figure": f"{name}_limits.png",
        "file": f"{name}_limits.json",
    }
    return dict(output_paths(out, names, force=force))


def _payload(arm: Any, d: Any, p: tuple[float, ...], seconds: float, failures: int) -> dict:
    gridded = d.cell > 0
    return {
        **arm.info(),
        **tool_identity(arm),
        "objective": d.objective,
        "limits": {j: [lo, hi] for j, lo, hi in zip(d.joints, d.lower, d.upper, strict=True)},
        "area": d.area if gridded else None,
        "cubes": d.tolerant if gridded else None,
        "targets": d.targets,
        "tolerant_targets": d.tolerant,
        "healthy": {
            "area": d.healthy_area if gridded else None,
            "cubes": d.healthy if gridded else None,
            "targets": d.healthy,
        },
        "tolerant_share": d.tolerant_share,
        "probability": d.probability,
        "failure_probability": dict(zip(d.joints, p, strict=True)),
        "failures": failures,
        "cube_size": d.cell**0.5 if gridded else None,
        "evaluations": d.evaluations,
        "seconds": seconds,
    }


def _write(targets: Any, d: Any, payload: dict, paths: dict[str, Any], force: bool) -> dict:
    from ftarm.io.files import atomic_write, dumps

    v = d.verdicts
    lines = [",".join(["x", "y", "healthy", "tolerant", *(f"share_{j}" for j in d.joints)])]
    lines[0] += ",probability"
    for i, (x, y) in enumerate(targets):
        shares = ",".join(f"{s:.6g}" for s in v.shares[i])
        lines.append(
            f"{x:.9g},{y:.9g},{int(v.healthy[i])},{int(v.tolerant[i])},{shares},"
            f"{d.probabilities[i]:.9g}"
        )
    atomic_write(paths["csv"], "\n".join(lines) + "\n", force=force)
    from ftarm.failure.limits_figure import limits_figure

    limits_figure(d, targets, paths["figure"], force=force)
    files = {k: str(v) for k, v in paths.items()}
    atomic_write(paths["file"], dumps({**payload, **files}) + "\n", force=force)
    return files


def _print(payload: dict) -> None:
    click.echo(
        f"{payload['robot']}: {payload['targets']} targets, objective {payload['objective']}, "
        f"{payload['evaluations']} evaluations in {payload['seconds']:.1f} s"
    )
    rows = [[j, f"{lo:.4f}", f"{hi:.4f}"] for j, (lo, hi) in payload["limits"].items()]
    click.echo(format_table(["joint", "lower [rad]", "upper [rad]"], rows))
    h = payload["healthy"]
    if payload["area"] is not None:
        click.echo(
            f"failure-tolerant area {payload['area']:.4f} m^2 ({payload['cubes']} squares); "
            f"healthy inside the box {h['area']:.4f} m^2 ({h['cubes']} squares)"
        )
    else:
        click.echo(f"failure tolerant {payload['tolerant_targets']} of {h['targets']} reachable")
    click.echo(
        f"tolerant share {100 * payload['tolerant_share']:.1f} %; mean P(complete) "
        f"{payload['probability']:.4f}"
    )
    if "file" in payload:
        click.echo(f"wrote {payload['csv']}, {payload['figure']}, {payload['file']}")
