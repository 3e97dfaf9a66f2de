"""``ftarm limits`` for a spatial arm: artificial limits designed with batched reach sweeps
(:mod:`ftarm.failure.spatial_limits`), judged by a reach sweep at the full effort."""

from __future__ import annotations

import shlex
from dataclasses import dataclass
from typing import Any

import click

from ftarm.cli.options import cell_notes
from ftarm.io.report import format_table


@dataclass(frozen=True)
class SpatialOptions:
    """What ``ftarm limits`` hands over for a spatial arm.

    Attributes:
        region, cube_size, targets_path, max_cells: The targets, as ``ftarm reach`` takes them.
        fixed: Ranges kept as given [rad or m].
        start: A box the search also starts from [rad or m].
        angles, bisections, starts: The verdict's effort (``ftarm reach``'s options).
        search_angles, search_bisections, search_starts: The search's cheaper effort.
        rounds: Confirmation sweeps.
        evaluations: Boxes the coordinate search scores per round.
        seed: Seed of the Sobol starts.
        constraints: The cell, clearance and margins.
        argv: The reach command's options for the cell and the failure probabilities (to
            repeat the verdict).
        robot_argv: The options that load the arm again (ROBOT or ``--urdf FILE``, its
            packages, tip, tool, joints, task and length; :func:`ftarm.cli.options.robot_argv`).
    """

    region: str | None
    cube_size: float
    targets_path: str | None
    max_cells: int
    fixed: dict[str, tuple[float, float]]
    start: dict[str, tuple[float, float]]
    angles: int
    bisections: int
    starts: int
    search_angles: int
    search_bisections: int
    search_starts: int
    rounds: int
    evaluations: int
    seed: int
    constraints: Any
    argv: tuple[str, ...]
    robot_argv: tuple[str, ...]


def spatial_targets(arm: Any, ref: Any, o: SpatialOptions) -> tuple[Any, Any, Any]:
    """The arm in the targets' task, the targets and the grid (``None`` for a file)."""
    import numpy as np

    from ftarm.cli.reach import _targets
    from ftarm.exceptions import InvalidInputError

    planar = _check_region(arm, ref, o)
    arm, targets, _, grid, _ = _targets(
        arm, ref, o.targets_path, None, o.region, o.cube_size, None, o.max_cells
    )
    if not planar and not {0, 1, 2} <= set(arm.task.rows):  # as a flat region, above
        raise click.UsageError(
            f"{arm.name} is a spatial arm: its targets file needs x, y and z columns (got "
            f"{', '.join(arm.task.row_names)})"
        )
    from ftarm.failure.bounds import DistanceBound

    bound = DistanceBound.of(arm)
    far = bound is not None and bool(np.all(bound.healthy_gap(targets[:, :3]) > o.cube_size))
    if o.region is not None and far:
        assert bound is not None
        raise InvalidInputError(
            f"the region {o.region} holds no target within {arm.name}'s reach "
            f"({bound.reach:.4g} m from its base); give a region that meets it",
            parameter="region",
        )
    if o.targets_path is not None and len(targets) > o.max_cells:
        raise click.UsageError(
            f"the targets file {o.targets_path} has {len(targets)} targets, over the cap of "
            f"{o.max_cells}; raise --max-cells or give fewer targets"
        )
    return arm, targets, grid


def _check_region(arm: Any, ref: Any, o: SpatialOptions) -> bool:
    """Refuse a region the design cannot take; whether the arm's tip moves in a plane."""
    # a flat region or targets file is for an arm whose tip moves in a plane (planar_4r): for
    # any other the tip's height would be left free, whatever --task says
    planar = _flat(arm)
    if o.region is not None and o.region.count(":") != 3 and not planar:
        raise click.UsageError(
            f"{arm.name} is a spatial arm: give a 3-D region x0:x1,y0:y1,z0:z1 (got {o.region})"
        )
    if o.region is not None and ref.task is not None:
        from ftarm.arm.tasks import resolve_task

        if any(i >= 3 for i in resolve_task(ref.task, arm.task.length).rows):
            raise click.UsageError(  # reach would name its --orientation, which limits lacks
                f"a --region's targets are cube centres, with no orientation for task "
                f"{ref.task}; give --task position, or a --targets file with x,y,z,roll,pitch,"
                "yaw columns for poses"
            )
    return planar


def _flat(arm: Any, samples: int = 24) -> bool:
    """Whether the arm's tip moves in a plane of constant z (within 1e-9 m at ``samples``
    seeded poses within its limits), as a planar arm that is not a 3R (``planar_4r``)."""
    import numpy as np

    lower = np.where(np.isfinite(arm.kin.lower), arm.kin.lower, -np.pi)  # continuous joints
    upper = np.where(np.isfinite(arm.kin.upper), arm.kin.upper, np.pi)
    q = np.random.default_rng(0).uniform(lower, upper, (samples, arm.n))
    z = [float(arm.tip_pose(row)[1][2]) for row in q]
    return max(z) - min(z) < 1e-9


def reach_command(o: SpatialOptions, limits: dict[str, tuple[float, float]]) -> str:
    """The ``ftarm reach`` command that gives the verdict again: the arm loaded as this run
    loaded it (a URDF's path and packages, the tip, the tool ...), the targets, the box as lock
    ranges, the verdict's effort, the cell and the failure probabilities."""
    where = (
        ["--region", str(o.region), "--cube-size", repr(o.cube_size)]
        if o.region is not None
        else ["--targets", str(o.targets_path)]
    )
    ranges = [a for j, (lo, hi) in limits.items() for a in ("--lock-range", f"{j}={lo!r}:{hi!r}")]
    effort = ["--angles", str(o.angles), "--bisections", str(o.bisections)]
    effort += ["--starts", str(o.starts), "--seed", str(o.seed)]
    argv = ["ftarm", "reach", *o.robot_argv, *where, *ranges, "--healthy-in-lock-ranges", *effort]
    return shlex.join([*argv, *o.argv])


def spatial_payload(arm: Any, design: Any, o: SpatialOptions, p: tuple[float, ...] | None) -> dict:
    """The JSON of a spatial design (keys as the planar one's, ``volume`` for ``area``; a flat
    grid, of an arm in a planar task, keeps ``area``)."""
    r = design.result
    grid = r.grid
    measure = None if grid is None else grid.cell_measure
    size_key = "area" if grid is not None and len(grid.shape) == 2 else "volume"
    reach = r.to_dict()
    payload: dict[str, Any] = {
        **arm.info(),
        **tool_identity(arm),
        "objective": design.objective,
        "method": "survey, coordinate search, confirmation sweeps (docs/theory.md §10)",
        "limits": {j: [lo, hi] for j, (lo, hi) in design.limits.items()},
        size_key: None if measure is None else r.tolerant_count * measure,
        "cubes": r.tolerant_count if grid is not None else None,
        "targets": len(r.targets),
        "tolerant_targets": r.tolerant_count,
        "healthy": {
            size_key: None if measure is None else r.reachable_count * measure,
            "cubes": r.reachable_count if grid is not None else None,
            "targets": r.reachable_count,
        },
        "tolerant_share": r.tolerant_share,
        "cube_size": None if grid is None else grid.size,
        "verdict": {
            "by": "reach sweep with the designed ranges, the healthy arm inside them",
            "effort": r.effort(),
            "verdicts": reach["search"]["verdicts"],
            "note": "a stranding interval or unreachable target is a search verdict at this "
            "effort (it may still be reachable); a tolerant target has a witness pose at "
            "every lock angle tried",
        },
        "search": {
            "effort": design.search_effort(),
            "evaluations": design.evaluations,
            "rounds": len(design.confirmed),
            "confirmed": list(design.confirmed),
            "predicted": design.predicted,
            "note": "the search's verdicts are search verdicts at its cheaper effort; only the "
            "final sweep, at the full effort, decides what is reported; `confirmed` and "
            "`predicted` are tolerant targets (objective area) or mean P(complete) (objective "
            "probability)",
        },
        "witness_check": reach["witness_check"],
        "constraints": reach["constraints"],
        "reach_command": reach_command(o, design.limits),
        "seconds": design.seconds,
    }
    if p is not None:
        from ftarm.failure.completion import reach_completion

        done = reach_completion(r, p)
        payload["failure_probability"] = dict(zip(arm.joint_names, p, strict=True))
        payload["probability"] = done.mean
        payload["probability_search_targets"] = done.search_targets
        payload["probability_resolution"] = done.resolution
        payload["_probabilities"] = done.values
    return payload


def tool_identity(arm: Any) -> dict[str, Any]:
    """``tool`` and ``tool_on``: what ``ftarm show --limits`` checks besides the tip."""
    from ftarm.arm.identity import arm_identity

    identity = arm_identity(arm)
    return {"tool": identity["tool"], "tool_on": identity["tool_on"]}


def spatial_csv(design: Any, values: Any) -> str:
    """One row per target: its position, healthy, tolerant, the joints that strand it, how a
    "no" is known (``search`` at the verdict's effort, or ``certified``), its healthy witness
    inside the box (``q_JOINT`` [rad or m], ``nan`` for none) and (with failure
    probabilities) P(complete)."""
    r = design.result
    names = r.info["joint_names"]
    head = [*r.columns, "healthy", "tolerant", "stranded_by", "verdict"]
    head += [f"q_{j}" for j in names]
    lines = [",".join(head + ([] if values is None else ["probability"]))]
    for i, t in enumerate(r.targets):
        row = [f"{v:.9g}" for v in t.target]
        row += [str(int(t.reachable)), str(int(t.tolerant))]
        row.append(" ".join(names[j.joint] for j in t.stranded_by))
        row.append(_verdict(t))
        q = [float("nan")] * len(names) if t.witness is None else t.witness
        row += [f"{v:.12g}" for v in q]
        if values is not None:
            row.append(f"{values[i]:.9g}")
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def _verdict(target: Any) -> str:
    """How a target's "no" is known: ``search`` or ``certified`` (empty for a tolerant one);
    a stranded target is ``certified`` only when every stranding interval is."""
    if not target.reachable:
        return str(target.verdict)
    kinds = {v for j in target.stranded_by for v in j.verdicts}
    if not kinds:
        return ""
    return "certified" if kinds == {"certified"} else "search"


def write_spatial(
    design: Any, payload: dict, values: Any, paths: dict[str, Any], force: bool
) -> dict:
    """The CSV, the figure (reach's, of the verdict) and the JSON; their paths."""
    from ftarm.failure.figures import reach_figure
    from ftarm.io.files import atomic_write, dumps

    atomic_write(paths["csv"], spatial_csv(design, values), force=force)
    reach_figure(design.result, paths["figure"], force=force)
    files = {k: str(v) for k, v in paths.items()}
    atomic_write(paths["file"], dumps({**payload, **files}) + "\n", force=force)
    return files


def stalled_hint(payload: dict, strands_most: str | None) -> str | None:
    """What to try when the area search found no box with a tolerant target: it counts
    tolerant targets, so where every box it scores counts 0 it has nothing to climb, while the
    probability objective scores each joint's free share of its range (on rtb-data's iiwa
    over 8 cubes of 0.1 m at a low effort: 0 tolerant after 240 boxes for the area, 2 after 30
    for the probability with every joint at 0.1)."""
    if (
        payload["objective"] != "area"
        or payload["tolerant_targets"]
        or not payload["healthy"]["targets"]
    ):
        return None
    narrow = "" if strands_most is None else f", or a --start box that narrows {strands_most}"
    return (
        "no box made a target failure tolerant: every box the search scored counts 0, so it "
        "had nothing to climb; try --objective probability with a --failure-probability for "
        f"every joint (it scores each joint's free share of its range){narrow}, or a smaller "
        "region"
    )


def print_spatial(payload: dict, strands_most: str | None = None) -> None:
    """The text of a spatial design (``strands_most``: the joint whose lock strands the most
    targets in the verdict, named by the hint of a search that found nothing)."""
    s, v = payload["search"], payload["verdict"]
    click.echo(
        f"{payload['robot']}: {payload['targets']} targets, objective {payload['objective']}; "
        f"{s['evaluations']} boxes scored in {s['rounds']} rounds, {payload['seconds']:.1f} s"
    )
    rows = [[j, f"{lo:.4f}", f"{hi:.4f}"] for j, (lo, hi) in payload["limits"].items()]
    click.echo(format_table(["joint", "lower [rad]", "upper [rad]"], rows))
    h = payload["healthy"]
    size = ""
    key, unit = ("area", "m^2") if "area" in payload else ("volume", "m^3")
    if payload[key] is not None:
        size = f", {payload[key]:.4g} {unit} of {h[key]:.4g} {unit}"
    share = payload["tolerant_share"]
    click.echo(
        f"failure tolerant: {payload['tolerant_targets']} of {h['targets']} reachable inside the "
        f"box{size} ({'-' if share is None else f'{100 * share:.1f} %'})"
    )
    e, se = v["effort"], s["effort"]
    click.echo(
        f"verdict: a reach sweep at the full effort ({e['starts']} starts, {e['angles']} angles, "
        f"{e['bisections']} bisections); {v['verdicts']['search']} search verdicts, "
        f"{v['verdicts']['certified']} certified"
    )
    confirmed = ", ".join(f"{v:.4g}" for v in s["confirmed"])
    what = "tolerant targets" if payload["objective"] == "area" else "mean P(complete)"
    click.echo(
        f"search: cheaper effort ({se['starts']} starts, {se['angles']} angles, "
        f"{se['bisections']} bisections), confirmed {what} [{confirmed}] (search verdicts)"
    )
    if "probability" in payload:
        click.echo(
            f"mean P(complete): {payload['probability']:.4f} (the verdict's sweep; "
            f"{payload['probability_search_targets']} targets count a search verdict)"
        )
    hint = stalled_hint(payload, strands_most)
    if hint is not None:
        click.echo(hint)
    for line in cell_notes(payload["constraints"]):  # "collisions: not checked", the floor
        click.echo(line)
    click.echo(f"repeat the verdict: {payload['reach_command']}")
    if "file" in payload:
        click.echo(f"wrote {payload['csv']}, {payload['figure']}, {payload['file']}")
