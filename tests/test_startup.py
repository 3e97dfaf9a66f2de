"""What starting ftarm costs: ``import ftarm``, ``ftarm --help`` and ``ftarm --version`` load
no Pinocchio, numba, NumPy or SciPy, and a single-pose audit compiles no kernel.

(No timing here: ``scripts/bench/bench.py`` measures the seconds; these tests check the cause.)
"""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("pinocchio", "numba", "numpy", "scipy", "matplotlib", "dask")


def _loaded(code: str) -> list[str]:
    probe = f"{code}\nimport sys\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=600
    )
    return out.stdout.split()


def test_import_ftarm_loads_nothing_heavy() -> None:
    assert _loaded("import ftarm; ftarm.__version__; ftarm.FtarmError") == []


def test_help_and_version_load_nothing_heavy() -> None:
    code = (
        "from ftarm.cli import main\n"
        "import contextlib, io\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['--help']) == 0\n"
        "    assert main(['--version']) == 0\n"
        "    assert main(['audit', '--help']) == 0\n"
    )
    assert _loaded(code) == []


def test_a_single_pose_audit_compiles_no_kernel() -> None:
    code = (
        "from ftarm.cli import main\n"
        "import contextlib, io\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['audit', 'panda']) == 0\n"
    )
    loaded = _loaded(code)
    assert "pinocchio" in loaded and "numpy" in loaded
    assert "numba" not in loaded
