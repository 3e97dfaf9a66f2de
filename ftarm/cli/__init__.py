"""The ``ftarm`` command line: a thin layer that parses, calls the library and prints.

Every command with ``--json`` prints one JSON object on stdout and nothing else there;
progress bars and notes go to stderr. Errors print ``ftarm: error: ...`` on one line and exit
with status 2 (usage and input errors) or 1 (anything else); ``--debug`` shows tracebacks.

This module holds the group and :func:`main`; the commands live one family per module
(:mod:`~ftarm.cli.paper`, :mod:`~ftarm.cli.arms`, :mod:`~ftarm.cli.search`,
:mod:`~ftarm.cli.show`) and share the options of :mod:`~ftarm.cli.options`.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator, Sequence

import click

from ftarm import __version__
from ftarm.cli.arms import audit_cmd, lock_cmd, robots_cmd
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
from ftarm.cli.search import atlas_cmd, compare_cmd, optimize_cmd
from ftarm.cli.show import show_cmd
from ftarm.exceptions import FtarmError
from ftarm.files import output_batch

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
    paper_cmd,
    design_cmd,
    robots_cmd,
    audit_cmd,
    lock_cmd,
    optimize_cmd,
    compare_cmd,
    atlas_cmd,
    show_cmd,
):
    cli.add_command(_command)


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived; raised so that every cleanup runs (not an ``Exception``)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _terminate(signum: int, frame: object) -> None:
    raise Terminated(signum)


@contextlib.contextmanager
def _stopping_signals() -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into :class:`Terminated` for the run (main thread only).

    Python's default for them ends the process at once, with no ``finally``: a half-written
    temporary file stays and a live meshcat server is orphaned. A signal the caller set to be
    ignored (``nohup``) stays ignored.
    """
    names = [n for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n)]
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    for name in names:
        signum = getattr(signal, name)
        if signal.getsignal(signum) is signal.SIG_DFL:
            previous[signum] = signal.signal(signum, _terminate)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status.

    0 on success; 2 for usage and input errors; 1 for anything else (no convergence, a bug);
    130 after Ctrl-C, 128 + N after signal N (SIGTERM, SIGHUP). Every file a run writes is
    published when it ends (:func:`ftarm.files.output_batch`): a failed or stopped run leaves
    none of its files and folders.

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
        with _stopping_signals(), output_batch():
            result = cli.main(args=args, prog_name="ftarm", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except (click.exceptions.Abort, KeyboardInterrupt):
        click.echo("ftarm: error: interrupted", err=True)
        return 128 + signal.SIGINT
    except Terminated as exc:
        click.echo(f"ftarm: error: stopped by {signal.Signals(exc.signum).name}", err=True)
        return 128 + exc.signum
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
    except MemoryError as exc:  # a size no cap caught: the run asked for too much
        if debug:
            raise
        detail = " ".join(str(exc).split()) or "the allocation failed"
        click.echo(
            f"ftarm: error: not enough memory for this run ({detail}); ask for less (fewer "
            "samples, joints or locked subsets)",
            err=True,
        )
        return 2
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
