"""Caps on the counts a command takes: every capped ``--X`` has its ``--max-X``, in one table.

A count over its cap is refused in one line before any work, and the line names the option
that raises the cap (``--angles 5000 is over the cap of 1,000 lock angles per joint; ask for
fewer, or raise --max-angles``). :func:`capped` adds the ``--max-...`` options of a command
and checks them before the command runs, so no command checks a cap of its own.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import click

from ftarm.executor import WORKERS_PER_CORE, max_local_workers


@dataclass(frozen=True)
class CountCap:
    """The cap on one count option.

    Attributes:
        option: The capped option (``"--angles"``); the command's parameter is its name.
        default: The cap unless ``--max-...`` raises it (``None``: ``machine`` gives it).
        what: What the count counts, plural (``"lock angles per joint"``).
        why: What grows with the count (said in ``--help``).
        machine: The cap of this machine, for a cap that depends on it (``default`` is
            ``None`` then), and how ``--help`` shows it.
    """

    option: str
    default: int | None
    what: str
    why: str
    machine: tuple[Callable[[], int], str] | None = None

    @property
    def name(self) -> str:
        """The command's parameter of the capped option (``angles``)."""
        return self.option.removeprefix("--").replace("-", "_")

    @property
    def max_option(self) -> str:
        """The option that raises the cap (``--max-angles``)."""
        return "--max-" + self.option.removeprefix("--")

    @property
    def max_name(self) -> str:
        """The command's parameter of :attr:`max_option` (``max_angles``)."""
        return "max_" + self.name

    def check(self, value: int | None, cap: int | None) -> int:
        """Refuse ``value`` over ``cap`` (``None``: the option was not given, or the cap is the
        machine's); the cap that holds.

        Raises:
            click.UsageError: naming the count, the cap and :attr:`max_option`.
        """
        if cap is None:
            assert self.machine is not None, self
            cap = self.machine[0]()
        if value is not None and value > cap:
            raise click.UsageError(
                f"{self.option} {value} is over the cap of {cap:,} {self.what}; ask for fewer, "
                f"or raise {self.max_option} ({self.why})"
            )
        return cap

    def click_option(self) -> Callable[[Any], Any]:
        """The ``--max-...`` option of this cap."""
        return click.option(
            self.max_option,
            self.max_name,
            default=self.default,
            show_default=self.machine is None,
            type=click.IntRange(min=1),
            help=f"Refuse {self.option} over this ({self.why})"
            + ("." if self.machine is None else f"; default: {self.machine[1]}."),
        )


#: Local Dask workers: more processes than the cores can run only compete for them.
WORKERS = CountCap(
    "--workers",
    None,
    "worker processes",
    "more than the cores can run only compete for them",
    (max_local_workers, f"{WORKERS_PER_CORE} per core"),
)

#: reach: lock angles per joint, bisections of each pair of angles, IK starts.
ANGLES = CountCap(
    "--angles",
    1_000,
    "lock angles per joint",
    "each is a batch of inverse kinematics for every joint",
)
BISECTIONS = CountCap(
    "--bisections", 20, "bisections", "each halves an interval again, for every joint"
)
STARTS = CountCap(
    "--starts", 10_000, "starts", "each start is an inverse kinematics run per target and angle"
)

#: limits (spatial arms): the search's cheaper reach sweeps, and the boxes it scores.
SEARCH_ANGLES = CountCap(
    "--search-angles", 1_000, "lock angles per joint", "each is a batch of inverse kinematics"
)
SEARCH_BISECTIONS = CountCap(
    "--search-bisections", 20, "bisections", "each halves an interval again, for every joint"
)
SEARCH_STARTS = CountCap(
    "--search-starts", 10_000, "starts", "each start is an inverse kinematics run per target"
)
EVALUATIONS = CountCap(
    "--evaluations", 100_000, "boxes per round", "each box may run inverse kinematics per target"
)

#: plan: waypoints of the path, failure times along it.
WAYPOINTS = CountCap(
    "--waypoints", 100_000, "waypoints", "each keeps a pose and is planned and recovered"
)
FAILURE_TIMES = CountCap(
    "--failure-times",
    100_000,
    "failure times",
    "every joint fails at each, and the rest of the path is recovered",
)

#: map: poses of the sampling stage.
MAP_SAMPLES = CountCap(
    "--samples", 16_000_000, "samples", "the sampling stage's time grows with them"
)


def capped(*caps: CountCap) -> Callable[[Any], Any]:
    """Give a command the ``--max-...`` option of each cap, and check its counts first.

    The counts are checked before the command's body runs; the ``max_...`` parameters are
    not passed on.
    """

    def decorate(func: Any) -> Any:
        @functools.wraps(func)
        def checked(*args: Any, **kwargs: Any) -> Any:
            for cap in caps:
                cap.check(kwargs.get(cap.name), kwargs.pop(cap.max_name))
            return func(*args, **kwargs)

        wrapped: Any = checked
        for cap in reversed(caps):
            wrapped = cap.click_option()(wrapped)
        return wrapped

    return decorate
