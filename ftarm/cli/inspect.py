"""``ftarm inspect``: what a robot description holds, and the commands to audit it."""

from __future__ import annotations

import math
from typing import Any

import click

from ftarm.cli.options import (
    CONTEXT,
    RobotRef,
    check_name,
    emit_json,
    robot_arguments,
    robot_options,
)
from ftarm.io.report import format_table


@click.command("inspect", context_settings=CONTEXT)
@robot_options
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def inspect_cmd(ref: RobotRef, as_json: bool) -> None:
    """The first look at an arm: its joints, chain, candidate tips, xacro arguments, reach and
    a suggested L, a non-singular nominal pose, its collision geometry and SRDF, and the
    command lines to audit and optimise it. Compiles nothing, so it answers in seconds."""
    from ftarm.audit.inspection import inspect_robot

    name = check_name(ref)
    found = inspect_robot(**robot_arguments(ref))
    if name is not None:
        found = renamed(found, name)
    for note in found.notes:
        click.echo(f"ftarm: note: {note}", err=True)
    if as_json:
        emit_json(found.to_dict())
        return
    for line in inspection_lines(found):
        click.echo(line)


def renamed(found: Any, name: str) -> Any:
    """The inspection ``found`` of an arm named ``name`` (``--name``): its commands name it too."""
    from dataclasses import replace

    commands = tuple(
        command.replace(f" {found.source} ", f" {found.source} --name {name} ", 1).replace(
            f" {found.robot}.html", f" {name}.html"
        )
        for command in found.commands
    )
    return replace(found, robot=name, commands=commands)


def _nominal(found: Any) -> str:
    """The suggested pose's values and units, without the opening bracket: ``0.1, 0.2] rad``."""
    unit = {j.name: j.unit for j in found.joints}
    units = {unit[name] for name in found.chain}
    if len(units) == 1:
        return ", ".join(f"{v:.3f}" for v in found.nominal) + f"] {units.pop()}"
    pairs = zip(found.nominal, found.chain, strict=True)
    return ", ".join(f"{v:.3f} {unit[n]}" for v, n in pairs) + "]"


def _limit(value: float) -> Any:
    return value if math.isfinite(value) else "none"


def inspection_lines(found: Any) -> list[str]:
    """The text of ``ftarm inspect``."""
    lines = [
        f"{found.robot} ({found.format}, {found.source}): {len(found.chain)} arm joints of "
        f"{len(found.joints)} movable, tip {found.tip} ({found.tip_note})",
        "",
    ]
    rows = [
        [j.name, j.kind, _limit(j.lower), _limit(j.upper), j.unit,
         "none" if j.velocity is None else j.velocity, "yes" if j.in_chain else "-"]
        for j in found.joints
    ]  # fmt: skip
    head = ["joint", "type", "lower", "upper", "unit", "velocity [unit/s]", "arm"]
    lines += [format_table(head, rows, digits=4), ""]
    lines.append("frames that look like a tool point, then branch ends: " + ", ".join(found.tips))
    if found.xacro_args:
        args = ", ".join(
            f"{k} (default {v!r})" if v is not None else f"{k} (no default)"
            for k, v in found.xacro_args.items()
        )
        lines.append(f"xacro arguments (--xacro-arg NAME:=VALUE): {args}")
    lines.append(
        f"reach {found.reach:.3g} m (first arm joint to the tip); suggested L = "
        f"{found.suggested_length:g} m, half the reach (--length; this run uses "
        f"{found.length:g} m)"
    )
    q = _nominal(found)
    lines.append(
        f"suggested nominal pose ({found.task} task): q = [{q}: worst case "
        f"{found.nominal_worst_case:.4g}, smallest singular value {found.nominal_sigma_min:.4g}"
    )
    lines.append(f"  {found.nominal_clearance}")
    geometry = "found" if found.collision_geometry else "none (collisions: not checked)"
    srdf = found.srdf or "none (self-collision pairs by MoveIt's rule)"
    lines.append(f"collision geometry: {geometry}; SRDF: {srdf}")
    if found.geometry_warning:
        lines.append(f"warning: {found.geometry_warning}")
    if found.dead_end:
        lines.append(f"dead end: {found.dead_end}")
    lines += ["", "next:", *(f"  {command}" for command in found.commands)]
    return lines
