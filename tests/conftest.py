"""Shared fixtures of the test suite."""

from pathlib import Path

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


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded random generator, the same in every test."""
    return np.random.default_rng(12345)
