"""The ``ftarm`` command line: a thin layer that parses, calls the library and prints.

Every command with ``--json`` prints one JSON object on stdout and nothing else there;
progress bars and notes go to stderr. Errors print ``ftarm: error: ...`` on one line and exit
with status 2 (usage and input errors) or 1 (anything else); ``--debug`` shows tracebacks.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Sequence
from typing import Any

import click
import numpy as np

from ftarm import __version__
from ftarm.exceptions import FtarmError
from ftarm.files import dumps
from ftarm.report import format_table

contextlib_exit = contextlib.ExitStack

CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


def emit_json(payload: dict[str, Any]) -> None:
    """Print the one JSON object of a ``--json`` run."""
    click.echo(dumps(payload))


@click.group(context_settings=CONTEXT)
@click.version_option(__version__, "--version", prog_name="ftarm")
@click.option("--debug", is_flag=True, help="Show full tracebacks on errors.")
def cli(debug: bool) -> None:
    """How well does a robot arm survive a joint failure, and where should it stand?

    Lock a joint of an m x n Jacobian J and column f is gone: the smallest singular value of
    what is left is the dexterity that survives; the minimum over joints is the pose's
    worst-case fault tolerance (Maciejewski 1990). Singular values are unitless when the
    task is (see --task and --length).
    """


@cli.command("paper", context_settings=CONTEXT)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of tables.")
@click.option(
    "--max-n",
    default=8,
    show_default=True,
    type=click.IntRange(2, 100),
    help="Largest number of joints n in the table of the bound.",
)
def paper_cmd(as_json: bool, max_n: int) -> None:
    """Reproduce every worked example of the seed paper's Section IV, and its errata.

    For each example: m, n, the worst-case dexterity the paper states, the value computed
    for each locked joint from the corrected matrix, the orthogonality error, and beside it
    a Givens design of the same size and the ideal bound sqrt((n - m) / n).
    """
    from ftarm import paper

    examples = paper.examples()
    errata = paper.errata()
    table = paper.bound_table(max_n)
    ok = all(e.ok for e in examples) and all(e["holds"] for e in errata)
    if as_json:
        emit_json(
            {
                "examples": [e.to_dict() for e in examples],
                "errata": errata,
                "bound": table,
                "ok": ok,
            }
        )
    else:
        click.echo("Section IV examples (values unitless; J has unit singular values)\n")
        rows = [
            [
                e.equation,
                e.m,
                e.n,
                e.stated,
                " ".join(f"{v:.12f}" for v in e.computed),
                e.orthogonality_error,
                e.givens_worst_case,
                e.ideal,
                "pass" if e.ok else "FAIL",
            ]
            for e in examples
        ]
        head = ["eq.", "m", "n", "stated", "computed f=1..n", "orth. err", "Givens", "ideal", ""]
        click.echo(format_table(head, rows))
        click.echo("\nErrata (printed equation -> corrected form, checked numerically)\n")
        for e in errata:
            mark = "confirmed" if e["holds"] else "NOT CONFIRMED"
            click.echo(f"  eq. {e['equation']}: {e['printed']}")
            click.echo(f"      -> {e['corrected']}")
            if e["printed_value"] is not None:
                click.echo(
                    f"      {e['check']}: printed {e['printed_value']:.3e}, "
                    f"corrected {e['corrected_value']:.3e} ({mark})"
                )
            else:
                click.echo(f"      {e['check']} ({mark})")
        click.echo("\nBound sqrt((n - m) / n) against Givens designs (seed 0)\n")
        click.echo(
            format_table(
                ["m", "n", "ideal", "Givens worst case", "sweeps"],
                [[r["m"], r["n"], r["ideal"], r["givens_worst_case"], r["sweeps"]] for r in table],
            )
        )
        click.echo(f"\n{'all checks pass' if ok else 'SOME CHECKS FAIL'}")
    if not ok:
        raise click.exceptions.Exit(1)


@cli.command("design", context_settings=CONTEXT)
@click.argument("m", type=int)
@click.argument("n", type=int)
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of the random start.")
@click.option(
    "--failures",
    default=1,
    show_default=True,
    type=int,
    help="Number of joints locked at once when measuring the design.",
)
@click.option(
    "--tol",
    default=1e-14,
    show_default=True,
    type=float,
    help="Squared column norms equal within this are not rotated (unitless).",
)
@click.option("--max-sweeps", default=100, show_default=True, type=int, help="Give up after this.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of tables.")
def design_cmd(
    m: int, n: int, seed: int, failures: int, tol: float, max_sweeps: int, as_json: bool
) -> None:
    """Build an ideal fault-tolerant M x N Jacobian with the Givens sweep algorithm.

    M is the task-space dimension and N the number of joints (1 <= M < N). Prints V^T, the
    Jacobian (its top M rows), the per-joint locked dexterity and the sweep history.
    """
    from ftarm.givens import givens_design
    from ftarm.measures import fault_tolerance

    design = givens_design(m, n, seed=seed, tol=tol, max_sweeps=max_sweeps)
    ft = fault_tolerance(design.jacobian, failures)
    if as_json:
        emit_json({**design.to_dict(), **ft.to_dict(), "seed": seed})
        return
    np.set_printoptions(precision=6, suppress=True, linewidth=160)
    click.echo(
        f"Givens design, m = {m}, n = {n}, seed {seed}: {design.sweeps} sweeps, "
        f"{design.rotations} rotations, orthogonality error "
        f"{design.orthogonality_error:.1e}\n"
    )
    click.echo(f"V^T (top {m} rows = J):\n{design.vt}\n")
    labels = [", ".join(str(j + 1) for j in s) for s in ft.subsets]
    rows = [[lab, v] for lab, v in zip(labels, ft.locked_sigma_min, strict=True)]
    click.echo(format_table([f"locked joint{'s' if failures > 1 else ''}", "f_sigma_m"], rows))
    click.echo(
        f"\nworst case {float(ft.worst_case):.12f}, ideal {ft.ideal:.12f}, "
        f"efficiency {float(ft.efficiency):.12f}"
    )
    click.echo("spread of R_i after each sweep: " + " ".join(f"{s:.1e}" for s in design.spread))


# -- arms -------------------------------------------------------------------------------


def _split(value: str | None) -> list[str] | None:
    if value is None:
        return None
    return [v.strip() for v in value.split(",") if v.strip()]


def _floats(value: str, what: str) -> list[float]:
    try:
        return [float(v) for v in value.replace(" ", "").split(",") if v != ""]
    except ValueError:
        raise click.BadParameter(f"{what} must be comma-separated numbers, got {value!r}") from None


def robot_options(func: Any) -> Any:
    """The options every command that takes ROBOT shares."""
    options = [
        click.argument("robot", required=False),
        click.option(
            "--urdf", type=click.Path(dir_okay=False), help="Any URDF file instead of ROBOT."
        ),
        click.option("--tip", help="Tip frame (default: the registry's, or the end of the chain)."),
        click.option(
            "--joints",
            help="Comma-separated arm joints (default: the chain from the root to the tip).",
        ),
        click.option(
            "--task",
            help="Task space: position, orientation, pose, planar, planar-pose, or rows such as "
            "x,y,wz (default: the robot's).",
        ),
        click.option(
            "--length",
            type=float,
            help="Characteristic length L [m] dividing linear rows (default: the robot's).",
        ),
    ]
    for option in reversed(options):
        func = option(func)
    return func


def load_robot(
    robot: str | None,
    urdf: str | None,
    tip: str | None,
    joints: str | None,
    task: str | None,
    length: float | None,
) -> Any:
    """Load the arm named by ROBOT or --urdf (a usage error when neither or both are given)."""
    from ftarm.arm import load_arm

    if robot is None and urdf is None:
        raise click.UsageError("give a ROBOT name (see 'ftarm robots') or --urdf PATH")
    if robot is not None and urdf is not None:
        raise click.UsageError("give a ROBOT name or --urdf PATH, not both")
    source = urdf if urdf is not None else robot
    assert source is not None
    return load_arm(
        source,
        tip=tip,
        joints=_split(joints),
        task=task,
        length=length,
    )


def pose_options(func: Any) -> Any:
    """--pose / --q."""
    func = click.option(
        "--q", "q_text", help="Configuration: one value per arm joint, comma-separated [rad or m]."
    )(func)
    func = click.option(
        "--pose", "pose_name", help="Named pose of the robot (default: ready, else middle)."
    )(func)
    func = click.option(
        "--allow-outside-limits", is_flag=True, help="Accept configurations outside the limits."
    )(func)
    return func


def resolve_q(arm: Any, pose_name: str | None, q_text: str | None, allow: bool) -> tuple[Any, str]:
    """The configuration from --pose or --q, and a label for it."""
    if pose_name is not None and q_text is not None:
        raise click.UsageError("give --pose or --q, not both")
    if q_text is not None:
        q = arm.check_q(_floats(q_text, "--q"), within_limits=not allow)
        return q, "given q"
    name = pose_name or ("ready" if "ready" in arm.poses else "middle")
    return arm.check_q(arm.pose(name), within_limits=not allow), f"pose {name!r}"


def _direction(u: Any, rows: Sequence[str]) -> str:
    order = np.argsort(-np.abs(u))
    parts = [f"{u[i]:+.2f} {rows[i]}" for i in order if abs(u[i]) >= 0.15][:3]
    return " ".join(parts)


def _progress(total: int, label: str) -> Any:
    return click.progressbar(length=total, label=label, file=sys.stderr, show_pos=True)


@cli.command("robots", context_settings=CONTEXT)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of a table.")
def robots_cmd(as_json: bool) -> None:
    """List the arms of the registry: name, joints n, tip frame, default task, description."""
    from ftarm.registry import registry

    entries = []
    from ftarm.arm import load_arm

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
            ["name", "n", "tip", "task", "L [m]", "description"],
            [
                [e["robot"], e["n"], e["tip"], e["task"], e["length"], e["description"]]
                for e in entries
            ],
        )
    )


@cli.command("audit", context_settings=CONTEXT)
@robot_options
@pose_options
@click.option(
    "--failures", default=1, show_default=True, type=int, help="Joints locked at once (k)."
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
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of the Sobol sequence.")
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
@click.option("--out", type=click.Path(file_okay=False), help="Folder for the CSV and PNG outputs.")
@click.option("--force", is_flag=True, help="Replace existing output files.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of tables.")
def audit_cmd(
    robot: str | None,
    urdf: str | None,
    tip: str | None,
    joints: str | None,
    task: str | None,
    length: float | None,
    pose_name: str | None,
    q_text: str | None,
    allow_outside_limits: bool,
    failures: int,
    max_subsets: int,
    samples: int | None,
    seed: int,
    threshold: float,
    trajectory: str | None,
    out: str | None,
    force: bool,
    as_json: bool,
) -> None:
    """Audit ROBOT's fault tolerance at a pose, along a trajectory, or over its workspace.

    At a pose: a row per joint with the dexterity left after its failure (f_sigma_m), its share
    of the healthy sigma_m, the range and null-space shares R_i and N_i, the relative
    manipulability and the task direction that loses most; then the worst case, the critical
    joint, the index (worst case / sigma_1), the ideal sqrt((n-m)/n) and the efficiency.
    """
    from ftarm import audit as audit_mod

    if samples is not None and trajectory is not None:
        raise click.UsageError("give --samples or --trajectory, not both")
    arm = load_robot(robot, urdf, tip, joints, task, length)
    if samples is not None:
        _audit_workspace(arm, samples, seed, threshold, failures, max_subsets, out, force, as_json)
        return
    if trajectory is not None:
        _audit_trajectory(
            arm, trajectory, failures, max_subsets, allow_outside_limits, out, force, as_json
        )
        return
    if out is not None:
        raise click.UsageError("--out goes with --samples or --trajectory")
    q, label = resolve_q(arm, pose_name, q_text, allow_outside_limits)
    result = audit_mod.audit_pose(
        arm, q, failures=failures, within_limits=not allow_outside_limits, max_subsets=max_subsets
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
    click.echo("q = [" + ", ".join(f"{v:.4f}" for v in q) + "]")
    click.echo("sigma = [" + ", ".join(f"{v:.4f}" for v in ft.sigma) + "]\n")
    share = ft.locked_share
    if failures == 1:
        rows = [
            [
                name,
                ft.locked_sigma_min[i],
                f"{100 * share[i]:.1f} %",
                ft.range_share[i],
                ft.null_share[i],
                ft.relative_manipulability[i],
                _direction(ft.worst_direction[i], rows_names),
            ]
            for i, name in enumerate(arm.joint_names)
        ]
        head = ["locked joint", "f_sigma_m", "left", "R_i", "N_i", "rel. manip.", "worst direction"]
    else:
        order = np.argsort(ft.locked_sigma_min)[:15]
        rows = [
            [
                "+".join(arm.joint_names[j] for j in ft.subsets[i]),
                ft.locked_sigma_min[i],
                f"{100 * share[i]:.1f} %",
                _direction(ft.worst_direction[i], rows_names),
            ]
            for i in order
        ]
        head = ["locked joints (15 weakest)", "f_sigma_m", "left", "worst direction"]
    click.echo(format_table(head, rows, digits=4))
    crit = "+".join(arm.joint_names[j] for j in ft.critical_subset)
    click.echo(
        f"\nworst case {float(ft.worst_case):.4f} (critical: {crit}); "
        f"index {float(ft.index):.4f}; ideal {ft.ideal:.4f}; efficiency {float(ft.efficiency):.3f}"
    )
    if ft.ideal == 0:
        click.echo(
            f"note: {arm.name} has no redundancy for this task (n - k + 1 <= m): any failure of "
            f"{failures} joint(s) leaves it unable to move in some direction"
        )


def _audit_workspace(
    arm: Any,
    samples: int,
    seed: int,
    threshold: float,
    failures: int,
    max_subsets: int,
    out: str | None,
    force: bool,
    as_json: bool,
) -> None:
    from ftarm.audit import audit_workspace, check_workspace
    from ftarm.files import atomic_open, check_writable, prepare_folder

    check_workspace(arm, samples, threshold, failures, max_subsets)
    csv_path = png_path = None
    if out is not None:
        folder = prepare_folder(out)
        csv_path = check_writable(folder / f"{arm.name}_workspace.csv", force=force)
        png_path = check_writable(folder / f"{arm.name}_workspace.png", force=force)
    with contextlib_exit() as stack:
        sink = None
        if csv_path is not None:
            handle = stack.enter_context(atomic_open(csv_path, "w", force=force))
            names = list(arm.joint_names)
            handle.write(",".join([*names, "worst_case", "index", "critical_joint"]) + "\n")

            def sink(Q: Any, ft: Any) -> None:
                crit = np.argmin(ft.locked_sigma_min, axis=-1)
                labels = np.array(["+".join(names[j] for j in s) for s in ft.subsets])[crit]
                for q, w, ix, lab in zip(Q, ft.worst_case, ft.index, labels, strict=True):
                    handle.write(",".join(f"{v:.9g}" for v in q) + f",{w:.9g},{ix:.9g},{lab}\n")

        bar = stack.enter_context(_progress(samples, f"{arm.name}: auditing {samples} poses"))
        result = audit_workspace(
            arm,
            samples,
            seed=seed,
            threshold=threshold,
            failures=failures,
            max_subsets=max_subsets,
            progress=bar.update,
            sink=sink,
        )
    if png_path is not None:
        from ftarm.plots import workspace_figure

        workspace_figure(result, png_path, force=force)
    payload = result.to_dict()
    if out is not None:
        payload["csv"] = str(csv_path)
        payload["figure"] = str(png_path)
    if as_json:
        emit_json(payload)
        return
    wc, ix = result.worst_case_distribution, result.index_distribution
    click.echo(
        f"{arm.name}: {samples} Sobol poses (seed {seed}), task {arm.task.name} (m = {arm.m}), "
        f"n = {arm.n}, L = {arm.length} m, {failures} locked joint(s)\n"
    )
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
        f"{100 * result.above_threshold:.1f} % of poses above threshold {threshold:g}\n"
    )
    shares = payload["critical_share"]
    click.echo(
        format_table(
            ["critical joint", "share of poses"],
            [[k, f"{100 * v:.1f} %"] for k, v in shares.items()],
        )
    )
    if out is not None:
        click.echo(f"\nwrote {csv_path} and {png_path}")


def _audit_trajectory(
    arm: Any,
    trajectory: str,
    failures: int,
    max_subsets: int,
    allow: bool,
    out: str | None,
    force: bool,
    as_json: bool,
) -> None:
    from ftarm.audit import audit_trajectory, read_trajectory
    from ftarm.files import check_writable, prepare_folder

    png_path = None
    if out is not None:
        png_path = check_writable(prepare_folder(out) / f"{arm.name}_trajectory.png", force=force)
    Q, time = read_trajectory(trajectory, arm.joint_names)
    result = audit_trajectory(
        arm, Q, time, failures=failures, within_limits=not allow, max_subsets=max_subsets
    )
    if png_path is not None:
        from ftarm.plots import trajectory_figure

        trajectory_figure(result, png_path, force=force)
    payload = result.to_dict()
    if png_path is not None:
        payload["figure"] = str(png_path)
    if as_json:
        emit_json(payload)
        return
    unit = "s" if result.has_time else "step"
    rows = [
        [f"{t:g}", w, c]
        for t, w, c in zip(
            payload["time"], payload["worst_case"], payload["critical_joint"], strict=True
        )
    ]
    if len(rows) > 40:
        stride = int(np.ceil(len(rows) / 40))
        rows = rows[::stride]
        click.echo(f"(every {stride}th of {payload['steps']} steps)")
    click.echo(format_table([f"time [{unit}]", "worst case", "critical joint"], rows, digits=4))
    click.echo(
        f"\nweakest step {payload['weakest_step']} at {payload['weakest_time']:g} {unit}: "
        f"worst case {payload['weakest_worst_case']:.4f} (critical: "
        f"{payload['weakest_critical_joint']}); ideal {payload['ideal']:.4f}"
    )
    if png_path is not None:
        click.echo(f"wrote {png_path}")


@cli.command("lock", context_settings=CONTEXT)
@robot_options
@click.option("--joint", required=True, help="The arm joint that fails and is locked.")
@click.option("--at", "value", required=True, type=float, help="Its locked value [rad or m].")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Output URDF file.")
@click.option("--force", is_flag=True, help="Replace an existing output file.")
@click.option("--allow-outside-limits", is_flag=True, help="Accept a value outside the limits.")
def lock_cmd(
    robot: str | None,
    urdf: str | None,
    tip: str | None,
    joints: str | None,
    task: str | None,
    length: float | None,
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
    from ftarm.lock import write_locked_urdf

    arm = load_robot(robot, urdf, tip, joints, task, length)
    path = write_locked_urdf(
        arm, joint, value, out, force=force, within_limits=not allow_outside_limits
    )
    click.echo(f"wrote {path}: {arm.name} with {joint} fixed at {value:g}")


# -- the best pose -----------------------------------------------------------------------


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


def search_options(func: Any) -> Any:
    """Options of the pose search."""
    from ftarm.optimize import DEFAULT_BUDGET, OBJECTIVES

    options = [
        click.option(
            "--objective",
            default="worst-case",
            show_default=True,
            type=click.Choice(OBJECTIVES),
            help="Maximise the minimum over failures of: the locked dexterity (worst-case), the "
            "same over sigma_1 (index), or sqrt(N_f) (relative-manipulability).",
        ),
        click.option(
            "--failures", default=1, show_default=True, type=int, help="Joints locked at once (k)."
        ),
        click.option(
            "--target",
            help="Tip target x,y,z [m] or x,y,z,roll,pitch,yaw [m, rad] in the world frame: the "
            "best pose among those that put the tip there.",
        ),
        click.option("--seed", default=0, show_default=True, type=int, help="Seed of the search."),
        click.option(
            "--budget",
            default=DEFAULT_BUDGET,
            show_default=True,
            type=float,
            help="Nominal work budget [s] (samples and local searches scale with it).",
        ),
        click.option(
            "--max-subsets",
            default=10_000,
            show_default=True,
            type=int,
            help="Refuse more than this many locked subsets C(n, k) per pose.",
        ),
    ]
    for option in reversed(options):
        func = option(func)
    return func


@cli.command("optimize", context_settings=CONTEXT)
@robot_options
@search_options
@click.option("--out", type=click.Path(file_okay=False), help="Folder for the result JSON.")
@click.option("--force", is_flag=True, help="Replace existing output files.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def optimize_cmd(
    robot: str | None,
    urdf: str | None,
    tip: str | None,
    joints: str | None,
    task: str | None,
    length: float | None,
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

    arm = load_robot(robot, urdf, tip, joints, task, length)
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


@cli.command("compare", context_settings=CONTEXT)
@robot_options
@click.option(
    "--pose",
    "pose_name",
    help="'best' (search it first), a named pose (default: ready, else middle).",
)
@click.option("--q", "q_text", help="Configuration, one value per joint [rad or m].")
@click.option("--allow-outside-limits", is_flag=True, help="Accept a pose outside the limits.")
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of the search (best).")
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
    robot: str | None,
    urdf: str | None,
    tip: str | None,
    joints: str | None,
    task: str | None,
    length: float | None,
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

    arm = load_robot(robot, urdf, tip, joints, task, length)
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
            np.degrees(comp.column_angle[i]),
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


@cli.command("atlas", context_settings=CONTEXT)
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
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def atlas_cmd(out: str, names: str | None, check: bool, force: bool, as_json: bool) -> None:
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
    if not check:
        prepare_folder(folder)
        for name in ("atlas.md", "atlas.json"):
            check_writable(folder / name, force=force)
    rows = atlas.atlas_rows(chosen, progress=lambda s: click.echo(f"atlas: {s}", err=True))
    summary = atlas.best_pose_summary(rows)
    if check:
        page = folder / "atlas.md"
        committed = page.read_text(encoding="utf-8") if page.exists() else ""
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


# The viewer command lives in its own module; it imports the shared options defined above.
from ftarm.cli_show import show_cmd  # noqa: E402

cli.add_command(show_cmd)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (0, 1 or 2).

    Args:
        argv: Arguments without the program name (default: ``sys.argv[1:]``).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args
    if debug:  # accepted anywhere on the line, not only before the command
        args = ["--debug", *[a for a in args if a != "--debug"]]
    if not [a for a in args if a != "--debug"]:
        args.append("--help")
    try:
        result = cli.main(args=args, prog_name="ftarm", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.exceptions.Abort:
        click.echo("ftarm: error: interrupted", err=True)
        return 1
    except click.ClickException as exc:
        if debug:
            raise
        message = " ".join(exc.format_message().split())
        click.echo(f"ftarm: error: {message} (see 'ftarm --help')", err=True)
        return 2
    except FtarmError as exc:
        if debug:
            raise
        click.echo(f"ftarm: error: {' '.join(str(exc).split())}", err=True)
        return exc.exit_status
    except KeyboardInterrupt:
        click.echo("ftarm: error: interrupted", err=True)
        return 1
    except Exception as exc:  # the one place that turns a bug into a clean message
        if debug:
            raise
        detail = " ".join(str(exc).split())
        click.echo(
            f"ftarm: error: internal error ({type(exc).__name__}: {detail}); "
            "rerun with --debug and report it",
            err=True,
        )
        return 1
    return int(result) if isinstance(result, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
