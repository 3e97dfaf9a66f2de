"""What the commands share: the context, ``--json`` output, and the ROBOT, pose and search options.

Each command module imports its helpers from here; none of them imports another command.
"""

from __future__ import annotations

import functools
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import click

from ftarm.cli.stops import raise_if_stopped

CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


def emit_json(payload: dict[str, Any]) -> None:
    """Print the one JSON object of a ``--json`` run."""
    from ftarm.io.files import dumps

    click.echo(dumps(payload))


def _split(value: str | None) -> list[str] | None:
    if value is None:
        return None
    return [v.strip() for v in value.split(",") if v.strip()]


def _floats(value: str, what: str) -> list[float]:
    try:
        return [float(v) for v in value.replace(" ", "").split(",") if v != ""]
    except ValueError:
        raise click.BadParameter(f"{what} must be comma-separated numbers, got {value!r}") from None


@dataclass(frozen=True)
class RobotRef:
    """The arm a command names: ROBOT or ``--urdf``, with its chain and task options.

    Attributes:
        robot: Registry name (or a URDF path) given as ROBOT.
        urdf: ``--urdf`` path (URDF or xacro).
        tip: ``--tip`` frame.
        joints: ``--joints``, comma-separated.
        task: ``--task``.
        length: ``--length`` [m].
        mjcf: ``--mjcf`` path.
        xacro_args: ``--xacro-arg`` values, each ``name:=value``.
        packages: ``--package`` values, each ``NAME=DIR``.
        package_dirs: ``--package-dir`` folders.
        tool: ``--tool`` text, ``x,y,z[,roll,pitch,yaw]``.
        name: ``--name``: the arm's name in outputs and file names (default: the file stem).
    """

    robot: str | None
    urdf: str | None
    tip: str | None
    joints: str | None
    task: str | None
    length: float | None
    mjcf: str | None = None
    xacro_args: tuple[str, ...] = ()
    packages: tuple[str, ...] = ()
    package_dirs: tuple[str, ...] = ()
    tool: str | None = None
    name: str | None = None


def robot_argv(ref: RobotRef) -> list[str]:
    """The options that load the arm ``ref`` names again, in the order ``--help`` gives them
    (for a command a run prints for the user to repeat, such as ``limits``' ``reach_command``).
    """
    argv = [] if ref.robot is None else [ref.robot]
    for flag, value in (("--urdf", ref.urdf), ("--mjcf", ref.mjcf)):
        if value is not None:
            argv += [flag, value]
    for flag, values in (
        ("--xacro-arg", ref.xacro_args),
        ("--package", ref.packages),
        ("--package-dir", ref.package_dirs),
    ):
        argv += [a for v in values for a in (flag, v)]
    for flag, value in (
        ("--name", ref.name),
        ("--tip", ref.tip),
        ("--tool", ref.tool),
        ("--joints", ref.joints),
        ("--task", ref.task),
        ("--length", None if ref.length is None else repr(ref.length)),
    ):
        if value is not None:
            argv += [flag, value]
    return argv


class AliasOption(click.Option):
    """An option whose names after the first are old spellings, accepted for one release and
    not shown in ``--help`` (``--cube-size`` was ``--cell-size``)."""

    def get_help_record(self, ctx: click.Context) -> tuple[str, str] | None:
        names = self.opts
        self.opts = names[:1]
        try:
            return super().get_help_record(ctx)
        finally:
            self.opts = names


def robot_options(func: Any) -> Any:
    """The options every command that takes ROBOT shares, handed over as one ``ref``."""

    @functools.wraps(func)
    def with_ref(
        *args: Any,
        robot: str | None,
        urdf: str | None,
        tip: str | None,
        joints: str | None,
        task: str | None,
        length: float | None,
        mjcf: str | None,
        xacro_args: tuple[str, ...],
        packages: tuple[str, ...],
        package_dirs: tuple[str, ...],
        tool: str | None,
        name: str | None,
        **kwargs: Any,
    ) -> Any:
        ref = RobotRef(
            robot,
            urdf,
            tip,
            joints,
            task,
            length,
            mjcf,
            tuple(xacro_args),
            tuple(packages),
            tuple(package_dirs),
            tool,
            name,
        )
        return func(*args, ref=ref, **kwargs)

    options = [
        click.argument("robot", required=False),
        click.option(
            "--urdf",
            type=click.Path(dir_okay=False),
            help="Any URDF file instead of ROBOT (.xacro and .urdf.xacro files are expanded).",
        ),
        click.option(
            "--mjcf",
            type=click.Path(dir_okay=False),
            help="A MuJoCo MJCF file instead of ROBOT (Pinocchio's MJCF parser).",
        ),
        click.option(
            "--xacro-arg",
            "xacro_args",
            multiple=True,
            metavar="NAME:=VALUE",
            help="An argument of the xacro file given with --urdf (repeatable).",
        ),
        click.option(
            "--package",
            "packages",
            multiple=True,
            metavar="NAME=DIR",
            help="The folder of the ROS package NAME, for package:// and $(find NAME) "
            "(repeatable; searched first).",
        ),
        click.option(
            "--package-dir",
            "package_dirs",
            multiple=True,
            type=click.Path(file_okay=False),
            metavar="ROOT",
            help="A folder holding ROS packages, found by package.xml name or folder name "
            "(repeatable; searched before ROS_PACKAGE_PATH and AMENT_PREFIX_PATH).",
        ),
        click.option(
            "--name",
            metavar="NAME",
            help="The arm's name in the outputs, their JSON and their file names (NAME_map.csv) "
            "instead of the file stem; with --urdf or --mjcf.",
        ),
        click.option("--tip", help="Tip frame (default: the registry's, or the end of the chain)."),
        click.option(
            "--tool",
            metavar="X,Y,Z[,R,P,Y]",
            help="A tool on the tip [m, rad], in the tip frame: the tool point becomes the tip.",
        ),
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
    wrapped: Any = with_ref
    for option in reversed(options):
        wrapped = option(wrapped)
    return wrapped


def load_robot(ref: RobotRef) -> Any:
    """Load the arm named by ROBOT or --urdf (a usage error when neither or both are given)."""
    from ftarm.arm.arm import load_arm

    name = check_name(ref)
    arm = load_arm(**robot_arguments(ref))
    for note in arm.notes:
        click.echo(f"ftarm: note: {note}", err=True)
    if name is not None:
        from dataclasses import replace

        arm = type(arm)(replace(arm.kin, name=name), arm.task, arm.defaults)
    return arm


def check_name(ref: RobotRef) -> str | None:
    """The ``--name`` of ``ref``, checked: letters, digits, ``.``, ``_`` and ``-`` (it names
    files), for a description file only (a registry arm keeps its name, which finds its
    SRDF and cell)."""
    import re

    if ref.name is None:
        return None
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}", ref.name):
        raise click.BadParameter(
            f"must be 1 to 100 letters, digits, '.', '_' or '-' (it names files), starting with a "
            f"letter or digit, got {ref.name!r}",
            param_hint="'--name'",
        )
    if ref.urdf is None and ref.mjcf is None and ref.robot is not None:
        from ftarm.arm.registry import registry

        if ref.robot in registry():
            raise click.UsageError(
                f"--name goes with a description file (--urdf, --mjcf or a path); the registry "
                f"arm {ref.robot} keeps its name"
            )
    return ref.name


def robot_arguments(ref: RobotRef) -> dict[str, Any]:
    """The keyword arguments of :func:`~ftarm.arm.arm.load_arm` for ROBOT, --urdf or --mjcf
    and their options (a usage error when none or two are given)."""
    given = [x for x in (ref.robot, ref.urdf, ref.mjcf) if x is not None]
    if not given:
        raise click.UsageError("give a ROBOT name (see 'ftarm robots') or --urdf PATH")
    if len(given) > 1:
        raise click.UsageError("give a ROBOT name, --urdf PATH or --mjcf PATH, not both")
    xacro_args = _xacro_args(ref.xacro_args)
    if xacro_args and ref.urdf is None and not str(ref.robot).endswith(".xacro"):
        raise click.UsageError("--xacro-arg goes with --urdf FILE.xacro")
    return {
        "name_or_path": given[0],
        "tip": ref.tip,
        "joints": _split(ref.joints),
        "task": ref.task,
        "length": ref.length,
        "format": "mjcf" if ref.mjcf is not None else "auto",
        "xacro_args": xacro_args,
        "packages": _packages(ref.packages),
        "package_dirs": ref.package_dirs,
        "tool": None if ref.tool is None else _floats(ref.tool, "--tool"),
    }


def _packages(values: Sequence[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for value in values:
        name, sep, folder = value.partition("=")
        if not sep or not name.strip() or not folder:
            raise click.BadParameter(f"expected NAME=DIR, got {value!r}", param_hint="'--package'")
        out[name.strip()] = folder
    return out


def _xacro_args(values: Sequence[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for value in values:
        name, sep, arg = value.partition(":=")
        if not sep or not name.strip():
            raise click.BadParameter(
                f"expected NAME:=VALUE, got {value!r}", param_hint="'--xacro-arg'"
            )
        out[name.strip()] = arg
    return out


def pose_options(best: str | None = None) -> Callable[[Any], Any]:
    """--pose / --q / --allow-outside-limits.

    Args:
        best: What ``--pose best`` finds, for the help of --pose (the command then handles
            'best' itself); None for a command without it.
    """
    if best is None:
        pose_help = "Named pose of the robot (default: ready, else middle)."
    else:
        pose_help = f"Named pose, or 'best' for {best} (default: ready, else middle)."
    options = [
        click.option("--pose", "pose_name", help=pose_help),
        click.option(
            "--q",
            "q_text",
            help="Configuration: one value per arm joint, comma-separated [rad or m].",
        ),
        click.option(
            "--q-from",
            "q_from",
            type=click.Path(dir_okay=False),
            metavar="FILE.json",
            help="Take --q from any ftarm JSON that holds a q (optimize, map, reach, ...).",
        ),
        click.option(
            "--allow-outside-limits", is_flag=True, help="Accept configurations outside the limits."
        ),
    ]

    def decorate(func: Any) -> Any:
        @functools.wraps(func)
        def with_q(*args: Any, q_from: str | None, **kwargs: Any) -> Any:
            if q_from is not None:
                if kwargs.get("q_text") is not None or kwargs.get("pose_name") is not None:
                    raise click.UsageError("give --q-from, --q or --pose, not two of them")
                kwargs["q_text"] = ",".join(repr(v) for v in q_from_json(q_from))
            return func(*args, **kwargs)

        wrapped: Any = with_q
        for option in reversed(options):
            wrapped = option(wrapped)
        return wrapped

    return decorate


def q_from_json(path: str) -> list[float]:
    """The configuration ``q`` of an ftarm JSON file: its top-level ``q``, else the first
    ``q`` found in its objects (breadth first: ``best.q``, ``pose.q``, ...).

    Raises:
        click.BadParameter: for a file that is not JSON or holds no list of numbers ``q``.
    """
    import json

    from ftarm.exceptions import InvalidInputError
    from ftarm.io.files import read_input

    data = read_input(path, "JSON", max_bytes=64 * 2**20, error=InvalidInputError)
    try:
        queue: list[Any] = [json.loads(data)]
    except (ValueError, UnicodeDecodeError) as exc:
        raise click.BadParameter(f"{path} is not JSON ({exc})", param_hint="'--q-from'") from None
    while queue:
        item = queue.pop(0)
        if isinstance(item, dict):
            q = item.get("q")
            if isinstance(q, list) and q and all(isinstance(v, (int, float)) for v in q):
                return [float(v) for v in q]
            queue.extend(v for v in item.values() if isinstance(v, (dict, list)))
        elif isinstance(item, list):
            queue.extend(v for v in item if isinstance(v, dict))
    raise click.BadParameter(
        f"{path} holds no q (a list of joint values); give the --json output of optimize, "
        "map, reach or audit",
        param_hint="'--q-from'",
    )


def resolve_q(arm: Any, pose_name: str | None, q_text: str | None, allow: bool) -> tuple[Any, str]:
    """The configuration from --pose or --q, and a label for it."""
    if pose_name is not None and q_text is not None:
        raise click.UsageError("give --pose or --q, not both")
    if q_text is not None:
        q = arm.check_q(_floats(q_text, "--q"), within_limits=not allow)
        return q, "given q"
    name = pose_name or ("ready" if "ready" in arm.poses else "middle")
    return arm.check_q(arm.pose(name), within_limits=not allow), f"pose {name!r}"


def joint_unit(arm: Any, joint: int) -> str:
    """``"m"`` for a prismatic arm joint, ``"rad"`` for the others."""
    return "m" if bool(arm.kin.prismatic[joint]) else "rad"


def joint_units(arm: Any) -> str:
    """The unit of every arm joint's value: ``"rad"``, ``"m"``, or ``"rad or m"`` for a mix."""
    units = {joint_unit(arm, j) for j in range(arm.n)}
    return units.pop() if len(units) == 1 else "rad or m"


def q_line(arm: Any, q: Any, digits: int = 4) -> str:
    """``q = [...]`` with its unit: ``rad`` (or ``m``) after the list when every joint has it,
    else each value's own (``[0.1000 m, 0.2000 rad]``)."""
    units = joint_units(arm)
    if units != "rad or m":
        return "q = [" + ", ".join(f"{v:.{digits}f}" for v in q) + f"] {units}"
    values = ", ".join(f"{v:.{digits}f} {joint_unit(arm, i)}" for i, v in enumerate(q))
    return f"q = [{values}]"


def physical_line(arm: Any, value: float) -> str:
    """The worst case ``value`` (unitless) in physical units, one line: the tip speed left in
    its weakest direction per rad/s of joint speed (:meth:`ftarm.arm.tasks.TaskSpace.physical`)."""
    text = physical_text(arm.task.physical(value), arm.length, bool(arm.kin.prismatic.any()))
    return f"worst case {value:.4f} ({text})"


def physical_text(phys: dict[str, Any], length: float, prismatic: bool = False) -> str:
    """The words of a ``worst_case_physical`` JSON object: ``x L = 0.5 m: 0.126 m/s of tip
    speed per rad/s of joint speed, in the weakest direction``."""
    linear, angular = phys["linear"], phys["angular"]
    scale = f"x L = {length:g} m"
    if linear is not None and angular is None:
        text = f"{scale}: {linear['value']:.4g} m/s of tip speed per rad/s of joint speed"
    elif linear is None:
        text = f"{angular['value']:.4g} rad/s of tip rotation per rad/s of joint speed"
    else:
        text = (
            f"per rad/s of joint speed: {linear['value']:.4g} m/s of tip speed ({scale}) "
            f"or {angular['value']:.4g} rad/s of tip rotation"
        )
    note = "; a prismatic joint's L m/s counts as 1 rad/s" if prismatic else ""
    return f"{text}, in the weakest direction{note}"


def offset_note(arm: Any, q: Any, failures: int, max_subsets: int) -> str | None:
    """The note when the worst case at ``q`` is capped by the offset from the last axes to the
    tip (:mod:`ftarm.audit.offset`), else ``None``."""
    from ftarm.audit.offset import offset_cap

    cap = offset_cap(arm, q, failures=failures, max_subsets=max_subsets)
    if cap is None or not cap.active:
        return None
    locked = "+".join(arm.joint_names[j] for j in cap.subset)
    wrist = ", ".join(arm.joint_names[j] for j in cap.wrist_joints)
    one = len(cap.wrist_joints) == 1
    where = f"the last axis ({wrist})" if one else f"the point where the last axes meet ({wrist})"
    verb = "moves" if one else "move"
    tie = ""
    if cap.critical and tuple(cap.critical) != tuple(cap.subset):
        critical = "+".join(arm.joint_names[j] for j in cap.critical)
        tie = (
            f" (near-tied with the critical {critical}: {cap.subset_value:.4f} against "
            f"{cap.worst_case:.4f})"
        )
    return (
        f"note: the worst case is capped by the {cap.offset:.3g} m offset from {where} to the "
        f"tip: with {locked} locked{tie}, only {wrist} {verb} the tip along "
        f"[{_direction(cap.direction, arm.task.row_names)}], by turning about that point, at "
        f"most {cap.cap:.4f} ({cap.cap * arm.length:.4g} m/s per rad/s) here; a longer tool "
        "(--tool X,Y,Z) raises it"
    )


def next_step(task: str) -> str:
    """What to try at a dead end (no redundancy, a structural zero) in ``task``."""
    if task == "position":
        return "next: a smaller task (--task planar or rows such as --task x,y) or more joints"
    return "next: the same command with --task position (the tip's position only)"


def echo_structure(structure: Any, *, blank_line: bool = False) -> None:
    """Print the structural finding (:mod:`ftarm.arm.structure`) when a joint's failure leaves
    the task singular at every pose (after a blank line with ``blank_line``)."""
    if structure is not None and structure.intolerant:
        if blank_line:
            click.echo("")
        names = ", ".join(structure.structurally_intolerant)
        click.echo(f"structurally intolerant: {names}: {structure.explanation}")
        click.echo(next_step(structure.task))
    elif structure is not None and structure.nearly:
        if blank_line:
            click.echo("")
        echo_near_structure(structure)


def echo_near_structure(structure: Any) -> None:
    """Print the warning on nearly intolerant joints: a search finds only what the small
    offsets of the description allow."""
    names = ", ".join(structure.nearly_intolerant)
    click.echo(
        f"warning: nearly structurally intolerant: {names}: {structure.near_warning}; every pose "
        "is nearly as bad, and a pose search finds only what those offsets allow"
    )
    click.echo(next_step(structure.task))


def resolve_pose(
    arm: Any,
    pose_name: str | None,
    q_text: str | None,
    allow: bool,
    *,
    effort: float,
    seed: int = 0,
    constraints: Any = None,
) -> tuple[Any, str]:
    """``resolve_q``, plus ``--pose best``: the pose ``ftarm optimize`` finds (worst case, one
    failure) with ``effort``, ``seed`` and ``constraints`` (``None``: the defaults, the arm's
    default cell). The one resolver of ``compare`` and ``show``."""
    if pose_name != "best":
        return resolve_q(arm, pose_name, q_text, allow)
    if q_text is not None:
        raise click.UsageError("give --pose or --q, not both")
    from ftarm.search.optimize import check_search, optimize_pose

    check_search(arm, effort=effort)
    compile_kernels_once()
    result = optimize_pose(arm, effort=effort, seed=seed, constraints=constraints)
    click.echo(
        f"{arm.name}: --pose best is the search of 'ftarm optimize' (worst-case, 1 failure, "
        f"seed {seed}, effort {effort:g}, the same cell): worst case "
        f"{float(result.measures.worst_case):.6f} at {q_line(arm, result.q, 6)}, in "
        f"{result.seconds:.1f} s; 'ftarm optimize --out DIR' then --q-from DIR/"
        f"{arm.name}_best_pose.json reuses a search",
        err=True,
    )
    return result.q, f"its best pose (seed {seed}, effort {effort:g})"


def _direction(u: Any, rows: Sequence[str]) -> str:
    import numpy as np

    order = np.argsort(-np.abs(u))
    parts = [f"{u[i]:+.2f} {rows[i]}" for i in order if abs(u[i]) >= 0.15][:3]
    return " ".join(parts)


def start_compiling(kernels: tuple[str, ...] | None = None) -> None:
    """At a command's start: compile the kernels it will use (default: those of batch
    measures, ``ftarm._kernels.BATCH``) in helper processes if their cache is empty, while the
    command loads its arm and cell; :func:`compile_kernels_once` then waits for them.

    Silent (an input error still prints one line); the helpers end with the command, needed
    or not (``optimize`` on an arm that needs no search).
    """
    from ftarm._kernels import BATCH, start_warm_up

    ctx = click.get_current_context(silent=True)
    if ctx is None or "ftarm_warm_up" in ctx.meta:
        return
    warm = start_warm_up(BATCH if kernels is None else kernels)
    if warm is not None:
        ctx.meta["ftarm_warm_up"] = warm
        ctx.call_on_close(warm.stop)


def compile_kernels_once(kernels: tuple[str, ...] | None = None) -> None:
    """Before batch work: compile the numba kernels it uses (default: those of batch
    measures, ``ftarm._kernels.BATCH``) if their cache is empty, saying so, or wait for the
    compilation :func:`start_compiling` began.

    Numba caches the compiled kernels, so only the first batch command after an install
    waits; the notes go to stderr, so ``--json`` output stays one object.
    """
    from ftarm._kernels import BATCH, missing_kernels, warm_up

    names = BATCH if kernels is None else kernels
    ctx = click.get_current_context(silent=True)
    warm = None if ctx is None else ctx.meta.pop("ftarm_warm_up", None)
    missing = missing_kernels(names)
    if warm is None:
        if missing:
            _say_compiling(missing, "")
            seconds = warm_up(missing)
            click.echo(f"ftarm: compiled in {seconds:.1f} s; later runs reuse them", err=True)
        return
    if missing:
        _say_compiling(missing, f", begun {time.perf_counter() - warm.started:.0f} s ago")
    seconds = warm.finish()
    rest = tuple(name for name in names if name not in warm.names)
    seconds += warm_up(rest) if rest else 0.0
    how = (
        ""
        if missing
        else f" in the background while the command set up: {', '.join(warm.compiling)}"
    )
    click.echo(f"ftarm: compiled in {seconds:.1f} s{how}; later runs reuse them", err=True)


def _say_compiling(names: tuple[str, ...], begun: str) -> None:
    from ftarm._kernels import compile_estimate

    click.echo(
        f"ftarm: compiling kernels (once, ~{compile_estimate(names):.0f} s on a quiet "
        f"machine{begun}): {', '.join(names)}...",
        err=True,
    )


def clock(seconds: float) -> str:
    """``1:05`` or ``1:02:05`` (hours, minutes, seconds) of a duration [s]."""
    t = max(round(seconds), 0)
    hours, rest = divmod(t, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02}:{secs:02}" if hours else f"{minutes}:{secs:02}"


class _Bar:
    """A progress bar on stderr with the time elapsed and left, and, once the first chunk is
    done, the whole stage's estimate in its label (a line of its own when stderr is not a
    terminal). Every update first checks for a swallowed stop signal
    (:func:`ftarm.cli.stops.raise_if_stopped`): a stopped run ends at its next chunk."""

    def __init__(self, total: int, label: str, started: float | None = None) -> None:
        self._label = label
        self._total = total
        self._count = 0
        self._given_start = started
        self._started = 0.0
        self._estimated = False
        self._bar = click.progressbar(
            length=total,
            label=label,
            file=sys.stderr,
            show_pos=True,
            show_eta=False,
            item_show_func=self._times,
        )

    def _times(self, _item: Any) -> str:
        text = f"elapsed {clock(time.perf_counter() - self._started)}"
        if self._bar.eta_known and not self._bar.finished:
            text += f", left ~{clock(self._bar.eta)}"
        return text

    def __enter__(self) -> _Bar:
        self._started = self._given_start or time.perf_counter()
        self._bar.__enter__()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._bar.__exit__(*exc)

    def update(self, steps: int) -> None:
        raise_if_stopped()
        self._count += steps
        if not self._estimated and 0 < self._count < self._total:
            self._estimated = True
            spent = time.perf_counter() - self._started
            whole = spent * self._total / self._count
            self._bar.label = (
                f"{self._label}: estimated ~{clock(whole)} in all (the first {self._count:,} of "
                f"{self._total:,} took {spent:.1f} s)"
            )
        self._bar.update(steps)


def _progress(total: int, label: str, started: float | None = None) -> Any:
    """A progress bar of ``total`` steps (:class:`_Bar`); ``started``: when its stage began
    (``time.perf_counter()``), for a bar made after its first chunk."""
    return _Bar(total, label, started)


class ObjectiveChoice(click.Choice):
    """The objective names, each also with a value after a colon (``slowed:0.5``): the name is
    checked here, the value by the objective (:func:`ftarm.search.objectives.get_objective`)."""

    def convert(self, value: Any, param: Any, ctx: Any) -> Any:
        name, sep, rest = str(value).partition(":")
        chosen = super().convert(name, param, ctx)
        return f"{chosen}:{rest}" if sep else chosen


def search_options(func: Any) -> Any:
    """Options of the pose search."""
    from ftarm.defaults import DEFAULT_EFFORT, DEFAULT_MAX_SUBSETS, OBJECTIVES

    options = [
        click.option(
            "--objective",
            default="worst-case",
            show_default=True,
            type=ObjectiveChoice(OBJECTIVES),
            help="Maximise the minimum over failures of: the locked dexterity (worst-case), the "
            "same over sigma_1 (index), sqrt(N_f) (relative-manipulability), the tool speed "
            "left in every direction, m/s, from the velocity limits (velocity-capacity), the "
            "dexterity left when the joint swings free, from the URDF's inertias "
            "(free-swinging), or the tool speed left when it slows to ALPHA of its limit "
            "(slowed:ALPHA; slowed alone is slowed:0.5).",
        ),
        click.option(
            "--failures", default=1, show_default=True, type=int, help="Joints locked at once (k)."
        ),
        click.option(
            "--target",
            help="Tip target x,y,z [m] or x,y,z,roll,pitch,yaw [m, rad] in the world frame: the "
            "best pose among those that put the tip there.",
        ),
        click.option(
            "--seed",
            default=0,
            show_default=True,
            type=click.IntRange(min=0),
            help="Seed of the search.",
        ),
        click.option(
            "--effort",
            default=DEFAULT_EFFORT,
            show_default=True,
            type=float,
            help="Work of the search (unitless): 32768 samples and 32 local runs per unit, "
            "about a second each on a quiet 2-core machine; the seconds taken are reported.",
        ),
        click.option(
            "--max-subsets",
            default=DEFAULT_MAX_SUBSETS,
            show_default=True,
            type=int,
            help="Refuse more than this many locked subsets C(n, k) per pose.",
        ),
    ]
    for option in reversed(options):
        func = option(func)
    return func


def cell_options(func: Any) -> Any:
    """--cell / --no-cell / --srdf: the arm's surroundings and its self-collision pairs."""
    options = [
        click.option(
            "--cell",
            "cell_file",
            type=click.Path(dir_okay=False),
            help="Cell file (TOML: planes, boxes, spheres, cylinders, meshes in the base frame; "
            "see docs/cli.md). Default: the registry arm's mounting plane (or the [cell] of the "
            "arm's TOML), else a floor through the base (z = 0).",
        ),
        click.option(
            "--no-cell",
            is_flag=True,
            help="No obstacles, not even the default floor (self-collision only).",
        ),
        click.option(
            "--srdf",
            type=click.Path(dir_okay=False),
            help="SRDF whose disabled pairs are not tested (default: the registry's or the arm "
            "TOML's; without "
            "one, adjacent links and pairs touching at every sampled pose).",
        ),
    ]
    for option in reversed(options):
        func = option(func)
    return func


def clearance_option(func: Any) -> Any:
    """--clearance METRES."""
    from ftarm.defaults import DEFAULT_CLEARANCE

    return click.option(
        "--clearance",
        default=DEFAULT_CLEARANCE,
        show_default=True,
        type=float,
        help="Smallest distance [m] between the arm's links and from the cell.",
    )(func)


def constraint_options(func: Any) -> Any:
    """The cell options, --clearance, --limit-margin and --no-collisions of the pose search."""
    options = [
        cell_options,
        clearance_option,
        click.option(
            "--limit-margin",
            type=float,
            help="Distance [rad or m] every joint keeps from its limits (default: 5 % of each "
            "joint's range, at most 0.1; continuous joints have none).",
        ),
        click.option(
            "--no-collisions",
            is_flag=True,
            help="Ignore the arm's body and its cell, and the limit margin unless given "
            "(the search of ftarm before clearances).",
        ),
    ]
    for option in reversed(options):
        func = option(func)
    return func


#: What the text output says when the cell is the default floor.
FLOOR_NOTE = (
    "cell: default floor through the base (z = 0); --cell FILE for yours, --no-cell for none"
)


def cell_notes(constraints: dict[str, Any]) -> list[str]:
    """What a text output says about the collision checks of a result's ``constraints`` key:
    ``collisions: not checked`` for an arm without collision geometry, the default floor when
    it is the cell, and a warning on collision meshes far from their links."""
    from ftarm.defaults import DEFAULT_FLOOR_SOURCE, NOT_CHECKED

    if constraints.get("collisions") == NOT_CHECKED:
        return ["collisions: not checked (this arm has no collision geometry)"]
    cell = constraints.get("cell") or {}
    lines = [FLOOR_NOTE] if cell.get("source") == DEFAULT_FLOOR_SOURCE else []
    if constraints.get("geometry_warning"):
        lines.append(f"warning: {constraints['geometry_warning']}")
    return lines


def load_cell_choice(cell_file: str | None, no_cell: bool) -> Any:
    """The cell of --cell / --no-cell: a Cell, or None for the default."""
    from ftarm.cell.obstacles import NO_CELL, load_cell

    if cell_file is not None and no_cell:
        raise click.UsageError("give --cell FILE or --no-cell, not both")
    if no_cell:
        return NO_CELL
    return None if cell_file is None else load_cell(cell_file)


def make_constraints(
    cell_file: str | None,
    no_cell: bool,
    srdf: str | None,
    clearance: float,
    limit_margin: float | None,
    no_collisions: bool,
) -> Any:
    """The :class:`ftarm.cell.constraints.Constraints` of the options."""
    from pathlib import Path

    from ftarm.cell.constraints import Constraints

    if clearance < 0:
        raise click.BadParameter(f"must be >= 0 [m], got {clearance:g}", param_hint="--clearance")
    if limit_margin is not None and limit_margin < 0:
        raise click.BadParameter(
            f"must be >= 0 [rad or m], got {limit_margin:g}", param_hint="--limit-margin"
        )
    return Constraints(
        collisions=not no_collisions,
        clearance=clearance,
        limit_margin=limit_margin,
        cell=load_cell_choice(cell_file, no_cell),
        srdf=None if srdf is None else Path(srdf),
    )


@dataclass(frozen=True)
class Placement:
    """Where a command's sweep runs: ``--workers`` and ``--scheduler`` (or FTARM_SCHEDULER).

    Attributes:
        workers: ``--workers``: start a local Dask cluster of this many processes.
        scheduler: ``--scheduler``: address of a running Dask scheduler.
        max_workers: ``--max-workers``: the most local workers (``None``: the machine's cap,
            :func:`ftarm.executor.max_local_workers`).
    """

    workers: int | None
    scheduler: str | None
    max_workers: int | None = None

    @property
    def given(self) -> bool:
        """Whether the user asked for anything but the embedded default."""
        return self.workers is not None or self.scheduler is not None

    def resolved(self) -> Placement:
        """With FTARM_SCHEDULER applied (when neither option is given)."""
        import os

        if self.given:
            return self
        env = os.environ.get("FTARM_SCHEDULER", "").strip()
        return Placement(None, env or None, self.max_workers)


def executor_options(func: Any) -> Any:
    """--workers / --scheduler, handed over as one ``placement``."""
    from ftarm.cli.caps import WORKERS
    from ftarm.executor import CONNECT_TIMEOUT

    @functools.wraps(func)
    def with_placement(
        *args: Any,
        workers: int | None,
        scheduler: str | None,
        max_workers: int | None,
        **kwargs: Any,
    ) -> Any:
        if workers is not None and scheduler is not None:
            raise click.UsageError("give --workers or --scheduler, not both")
        cap = WORKERS.check(workers, max_workers)
        return func(*args, placement=Placement(workers, scheduler, cap), **kwargs)

    options = [
        click.option(
            "--workers",
            type=click.IntRange(min=1),
            help="Run the chunks on a local Dask cluster of this many worker processes "
            "(listening on 127.0.0.1 only). Needs ftarm[distributed].",
        ),
        WORKERS.click_option(),
        click.option(
            "--scheduler",
            metavar="ADDRESS",
            help="Run the chunks on the running Dask scheduler at ADDRESS (tcp://HOST:PORT, "
            f"or tls://...); default $FTARM_SCHEDULER. Gives up after {CONNECT_TIMEOUT:g} s "
            "without an answer. Needs ftarm[distributed].",
        ),
    ]
    wrapped: Any = with_placement
    for option in reversed(options):
        wrapped = option(wrapped)
    return wrapped


def open_placement(placement: Placement) -> Any:
    """The executor of ``placement`` (a context manager); its notes go to stderr."""
    from ftarm.executor import open_executor

    where = placement.resolved()
    return open_executor(
        where.workers,
        where.scheduler,
        max_workers=where.max_workers,
        notes=lambda text: click.echo(text, err=True),
    )
