"""Shared fixtures of the test suite, and the time each tier took (printed at the end)."""

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import settings

import ftarm

# No test may depend on timing: hypothesis's default 200 ms deadline per example fails on a
# loaded machine, so the suite's profile has none (a test may still tighten max_examples).
settings.register_profile("ftarm", deadline=None)
settings.load_profile("ftarm")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """A test that starts Dask processes is slow too: the fast tier never starts a cluster."""
    for item in items:
        if item.get_closest_marker("cluster") is not None:
            item.add_marker(pytest.mark.slow)


def pytest_report_header() -> str:
    """Which ftarm the suite tests: the checkout, or an installed wheel (as in CI)."""
    return f"ftarm {ftarm.__version__} from {Path(ftarm.__file__).parent}"


#: Per tier ("fast", "slow", "cluster"): [tests, seconds of setup + call + teardown].
_TIERS: dict[str, list[float]] = defaultdict(lambda: [0, 0.0])


def _tier(keywords: Any) -> str:
    if "cluster" in keywords:
        return "cluster"
    return "slow" if "slow" in keywords else "fast"


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    """Add the test's phases to its tier's time."""
    tier = _TIERS[_tier(report.keywords)]
    tier[1] += report.duration
    if report.when == "call":
        tier[0] += 1


def pytest_terminal_summary(terminalreporter: Any) -> None:
    """One line per tier: its tests and the seconds they took (CI prints it on every run)."""
    if not _TIERS:
        return
    parts = [
        f"{name} {int(_TIERS[name][0])} tests in {_TIERS[name][1]:.0f} s"
        for name in ("fast", "slow", "cluster")
        if name in _TIERS
    ]
    workers = getattr(terminalreporter.config.option, "numprocesses", None) or 0
    # Under pytest-xdist each test's seconds are its worker's: the tiers add up to about
    # the workers' count times the wall time.
    where = f"; seconds summed over {workers} workers" if workers > 1 else ""
    terminalreporter.write_line(
        "tiers: " + "; ".join(parts) + f" (cluster tests are slow too{where})"
    )


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded random generator, the same in every test."""
    return np.random.default_rng(12345)
