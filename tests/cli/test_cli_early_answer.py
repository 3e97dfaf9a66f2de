"""An answer that needs no search needs no compiled kernels: ``optimize`` of a structurally
intolerant or non-redundant arm answers without compiling anything (no wait on a fresh
install), and says which next command to try."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ftarm.arm.arm import load_arm
from ftarm.search.optimize import search_needed


@pytest.mark.parametrize(
    ("robot", "why"), [("srs_7r", "structurally intolerant"), ("ur5", "not redundant")]
)
def test_optimize_answers_without_compiling(tmp_path: Path, robot: str, why: str) -> None:
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    done = subprocess.run(
        [sys.executable, "-m", "ftarm", "optimize", robot, "--json"],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    assert payload["value"] == 0.0
    assert payload["convergence"]["message"].startswith(f"no search: {why}")
    assert "compiling kernels" not in done.stderr
    assert not any(cache.rglob("*.nbi")), "a kernel was compiled"


def test_search_needed() -> None:
    assert not search_needed(load_arm("srs_7r", task="pose"))
    assert search_needed(load_arm("srs_7r", task="position"))
    assert not search_needed(load_arm("ur5", task="pose"))
    # The tip's speed left is not zero where the pose's dexterity is: a search is run.
    assert search_needed(load_arm("srs_7r", task="pose"), "velocity-capacity")
