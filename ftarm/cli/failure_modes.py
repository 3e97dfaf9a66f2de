"""``ftarm audit --failure MODE``: a joint that swings free or slows down, and the speed left.

Parses nothing itself: ``audit`` hands over the arm, the pose and the options; this module calls
:func:`ftarm.failure.modes.audit_failure_mode` and prints the table, or the JSON.
"""

from __future__ import annotations

from typing import Any

import click

from ftarm.cli.options import emit_json, resolve_q
from ftarm.io.report import format_table


def parse_velocity_limits(text: str | None) -> list[float] | None:
    """``--velocity-limits V1,V2,...`` [rad/s or m/s], or ``None``."""
    if text is None:
        return None
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise click.BadParameter(
            f"give comma-separated numbers [rad/s or m/s], got {text!r}",
            param_hint="--velocity-limits",
        ) from None


def _cap(value: float | None, unit: str) -> str:
    return "-" if value is None else f"{value:.3f} {unit}"


def _rows(audit: Any, prismatic: Any, free: bool) -> tuple[list[str], list[list[Any]]]:
    head = ["failed joint", "sigma_min", "speed left", "turn rate left"]
    if free:
        head += ["drift", "rests at", "then locked"]
    rows = []
    units = ["m" if p else "rad" for p in prismatic]
    for joint, unit in zip(audit.joints, units, strict=True):
        row: list[Any] = [
            joint.name,
            joint.sigma_min,
            _cap(joint.capacity.linear, "m/s"),
            _cap(joint.capacity.angular, "rad/s"),
        ]
        if free:
            import numpy as np

            row += [
                f"{float(np.linalg.norm(joint.drift_linear)):.3f} m/s²",
                f"{joint.rest:.4f} {unit}",
                joint.sigma_min_at_rest,
            ]
        rows.append(row)
    return head, rows


def print_failure_mode(
    arm: Any,
    pose_name: str | None,
    q_text: str | None,
    allow: bool,
    failure: str,
    velocity_limits: str | None,
    as_json: bool,
) -> None:
    """Audit one pose for one failure mode and print it (``--json``: one object)."""
    from ftarm.failure.modes import audit_failure_mode

    q, label = resolve_q(arm, pose_name, q_text, allow)
    audit = audit_failure_mode(
        arm,
        q,
        failure,
        velocity_limits=parse_velocity_limits(velocity_limits),
        within_limits=not allow,
    )
    if as_json:
        emit_json(audit.to_dict())
        return
    what = {
        "locked": "each joint in turn locks",
        "free": "each joint in turn swings free under gravity, the others hold; then its "
        "brake locks it where it rests",
        "slow": f"each joint in turn keeps {audit.failure.alpha:g} of its speed",
    }[audit.failure.kind]
    click.echo(
        f"{arm.name} at {label}: failure {audit.failure.label} ({what}); task {arm.task.name}, "
        f"L = {arm.length} m, tip {arm.tip}"
    )
    unit = {True: "m", False: "rad"}
    click.echo(
        "q = ["
        + ", ".join(f"{v:.4f} {unit[bool(p)]}" for v, p in zip(q, arm.kin.prismatic, strict=True))
        + "]"
    )
    source = "given" if velocity_limits is not None else "from the description"
    click.echo(
        f"velocity limits ({source}): "
        + ", ".join(
            f"{v:g} {'m/s' if p else 'rad/s'}"
            for v, p in zip(audit.limits, arm.kin.prismatic, strict=True)
        )
        + "\n"
    )
    head, rows = _rows(audit, arm.kin.prismatic, audit.failure.kind == "free")
    click.echo(format_table(head, rows, digits=4))
    worst = audit.worst_capacity()
    click.echo(
        f"\nworst case {audit.worst_case:.4f} ({audit.worst_joint}); "
        "speed guaranteed in every direction: healthy "
        f"{_cap(audit.healthy.linear, 'm/s')}, {_cap(audit.healthy.angular, 'rad/s')}; "
        f"after the worst failure {_cap(worst.linear, 'm/s')}, {_cap(worst.angular, 'rad/s')}"
    )
    if audit.failure.kind == "free":
        click.echo(
            "drift: the tip's acceleration at rest while the other joints hold still; 'rests "
            "at': where gravity brings the free joint (a stable equilibrium or its limit)"
        )
