"""``--failure-probability JOINT=P``: each joint's chance of failing during the task, shared by
``limits``, ``reach``, ``map`` and ``plan`` (one parser; the check is
:func:`ftarm.failure.completion.check_probabilities`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import click


def parse_pairs(values: tuple[str, ...], flag: str, form: str) -> dict[str, str]:
    """``("J=V", ...)`` as ``{"J": "V"}`` (a usage error for a bad or repeated entry)."""
    out: dict[str, str] = {}
    for value in values:
        name, sep, rest = value.partition("=")
        if not sep or not name.strip() or not rest.strip():
            raise click.BadParameter(f"expected {form}, got {value!r}", param_hint=f"'{flag}'")
        if name.strip() in out:
            raise click.BadParameter(f"{name.strip()} is given twice", param_hint=f"'{flag}'")
        out[name.strip()] = rest.strip()
    return out


def parse_probabilities(values: tuple[str, ...]) -> dict[str, float]:
    """``("joint2=0.1", ...)`` as ``{"joint2": 0.1}``."""
    out = {}
    for name, text in parse_pairs(values, "--failure-probability", "JOINT=P").items():
        try:
            out[name] = float(text)
        except ValueError:
            raise click.BadParameter(
                f"expected JOINT=P with P a number, got {name}={text}",
                param_hint="'--failure-probability'",
            ) from None
    return out


def checked_probabilities(
    values: tuple[str, ...], joints: Sequence[str]
) -> tuple[float, ...] | None:
    """Each joint's ``--failure-probability`` (0 for a joint not named), checked before any
    work, or ``None`` when none is given; one failure survivable (the commands that count two,
    as ``limits --failures 2``, check with :func:`~ftarm.failure.completion.check_probabilities`).

    Raises:
        click.BadParameter: for an entry that is not ``JOINT=P``.
        InvalidInputError: for an unknown joint, a probability outside [0, 1], or a sum past 1
            with one failure survivable.
    """
    if not values:
        return None
    from ftarm.failure.completion import check_probabilities

    return check_probabilities(parse_probabilities(values), joints, two_failures=False)


def failure_probability_option(text: str) -> Any:
    """The repeatable ``--failure-probability JOINT=P`` option, with this help ``text``."""
    return click.option(
        "--failure-probability",
        "failure_probability",
        multiple=True,
        metavar="JOINT=P",
        help=text,
    )
