"""The ``ftarm`` command line: a thin layer that parses, calls the library and prints.

Every command with ``--json`` prints one JSON object on stdout and nothing else there;
progress bars and notes go to stderr. Errors print ``ftarm: error: ...`` on one line and exit
with status 2 (usage and input errors) or 1 (anything else); ``--debug`` shows tracebacks.

This module holds the group and :func:`main`; the commands live one family per module
(:mod:`~ftarm.cli.paper`, :mod:`~ftarm.cli.arms`, :mod:`~ftarm.cli.search`,
:mod:`~ftarm.cli.map`, :mod:`~ftarm.cli.reach`, :mod:`~ftarm.cli.plan`,
:mod:`~ftarm.cli.show`) and share the options of :mod:`~ftarm.cli.options`.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Sequence

import click

from ftarm._version import __version__
from ftarm.cli.arms import audit_cmd, lock_cmd, robots_cmd
from ftarm.cli.inspect import inspect_cmd
from ftarm.cli.limits import limits_cmd
from ftarm.cli.map import map_cmd
from ftarm.cli.options import (
    CONTEXT,
    emit_json,
    load_robot,
    pose_options,
    resolve_q,
    robot_options,
    search_options,
)
from ftarm.cli.paper import design_cmd, paper_cmd
from ftarm.cli.plan import plan_cmd
from ftarm.cli.reach import reach_cmd
from ftarm.cli.search import atlas_cmd, compare_cmd, optimize_cmd
from ftarm.cli.show import show_cmd
from ftarm.cli.stops import Terminated, raise_if_stopped, stop_behind, stopping_signals
from ftarm.cli.synthesize import synthesize_cmd
from ftarm.exceptions import FtarmError, OutsideLimitsError

__all__ = [
    "CONTEXT",
    "cli",
    "emit_json",
    "load_robot",
    "main",
    "pose_options",
    "resolve_q",
    "robot_options",
    "search_options",
]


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


for _command in (
    inspect_cmd,
    paper_cmd,
    design_cmd,
    robots_cmd,
    audit_cmd,
    lock_cmd,
    optimize_cmd,
    compare_cmd,
    atlas_cmd,
    map_cmd,
    reach_cmd,
    limits_cmd,
    plan_cmd,
    show_cmd,
    synthesize_cmd,
):
    cli.add_command(_command)


#: The flag of each library parameter that errors name (:attr:`FtarmError.parameter`).
PARAMETER_FLAGS = {
    "region": "--region",
    "cell_size": "--cube-size",
    "angles": "--angles",
    "tool": "--tool",
    "cell": "--cell FILE or --no-cell",
    "effort": "--effort",
    "failure_probability": "--failure-probability",
    "fix": "--fix",
    "force": "--force",
    "max_joints": "--max-joints",
    "max_samples": "--max-samples",
    "max_subsets": "--max-subsets",
    "package_dirs": "--package-dir",
    "packages": "--package",
    "polish_cells": "--polish",
    "samples": "--samples",
    "target": "--target",
    "task": "--task",
    "threshold": "--threshold",
    "time_column": "--time-column",
    "tip": "--tip FRAME",
    "value": "--at",
}

#: What the command line adds to an error of each class: the flag that is the way out.
ERROR_HINTS: dict[type[FtarmError], str] = {
    OutsideLimitsError: " or pass --allow-outside-limits",
}


def error_message(exc: FtarmError) -> str:
    """The one-line message of a library error in the command line's words: the parameter at
    fault named by its flag, and the flag that is the way out."""
    message = " ".join(str(exc).split())
    for parameter in (exc.parameter, *exc.related_parameters):
        flag = PARAMETER_FLAGS.get(parameter or "")
        if flag is not None:
            message = message.replace(f"`{parameter}`", flag)
    for cls, hint in ERROR_HINTS.items():
        if isinstance(exc, cls):
            message += hint
    return message


def _arguments(argv: Sequence[str] | None) -> tuple[list[str], bool]:
    """The arguments for click, with ``--debug`` moved first, and whether it was given."""
    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args
    if debug:  # accepted anywhere on the line, not only before the command
        args = ["--debug", *[a for a in args if a != "--debug"]]
    if not [a for a in args if a != "--debug"]:
        args.append("--help")
    return args, debug


def _failure(exc: Exception) -> tuple[str, int]:
    """The one-line message and exit status of an error that ended a command."""
    if isinstance(exc, click.ClickException):
        return f"{' '.join(exc.format_message().split())} (see 'ftarm --help')", 2
    if isinstance(exc, FtarmError):
        return error_message(exc), exc.exit_status
    if isinstance(exc, MemoryError):  # a size no cap caught: the run asked for too much
        detail = " ".join(str(exc).split()) or "the allocation failed"
        return (
            f"not enough memory for this run ({detail}); ask for less (fewer samples, joints "
            "or locked subsets)",
            2,
        )
    detail = " ".join(str(exc).split())
    return (
        f"internal error ({type(exc).__name__}: {detail}); rerun with --debug and report it",
        1,
    )


def _stopped(stop: BaseException) -> int:
    """Say how a stopped run ended (one line); its exit status (130, or 128 + N)."""
    if isinstance(stop, Terminated):
        click.echo(f"ftarm: error: stopped by {signal.Signals(stop.signum).name}", err=True)
        return 128 + stop.signum
    click.echo("ftarm: error: interrupted", err=True)
    return 128 + signal.SIGINT


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status.

    0 on success; 2 for usage and input errors; 1 for anything else (no convergence, a bug);
    130 after Ctrl-C, 128 + N after signal N (SIGTERM, SIGHUP). Every file a run writes is
    published when it ends (:func:`ftarm.io.files.output_batch`): a failed or stopped run leaves
    none of its files and folders.

    Args:
        argv: Arguments without the program name (default: ``sys.argv[1:]``).
    """
    args, debug = _arguments(argv)
    try:
        from ftarm.io.files import output_batch  # not at import: --help loads nothing heavy

        with stopping_signals(keep=argv is None), output_batch():
            result = cli.main(args=args, prog_name="ftarm", standalone_mode=False)
            if not isinstance(result, int) or result == 0:  # not a stop the command handled
                raise_if_stopped()  # a stop that some code swallowed: publish nothing
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except (click.exceptions.Abort, KeyboardInterrupt, Terminated) as exc:
        return _stopped(exc)
    except Exception as exc:  # the one place that turns an error, or a bug, into one line
        stop = stop_behind(exc)  # a signal inside a numba call comes out as SystemError
        if stop is not None:
            return _stopped(stop)
        if debug:
            raise
        message, status = _failure(exc)
        click.echo(f"ftarm: error: {message}", err=True)
        return status
    return int(result) if isinstance(result, int) else 0
