"""Tests of ftarm.audit.figures: figures drawn into the caller's axes or a new figure, and returned.

Importing ftarm or its plots never picks a matplotlib backend, and no command changes NumPy's
print options for the process.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import run
from figure_checks import assert_filled, assert_no_overlapping_labels
from matplotlib.figure import Figure
from PIL import Image

from ftarm import audit_trajectory, audit_workspace, compare_with_ideal, load_arm
from ftarm.audit.figures import comparison_figure, trajectory_figure, workspace_figure


@pytest.fixture(scope="module")
def planar() -> object:
    return load_arm("planar_4r")


@pytest.mark.slow
def test_figures_are_returned_and_drawn_into_given_axes(planar: object, tmp_path: Path) -> None:
    arm = planar
    ws = audit_workspace(arm, 200, seed=1)  # type: ignore[arg-type]
    Q = arm.sample(12, seed=2)  # type: ignore[attr-defined]
    traj = audit_trajectory(arm, Q)  # type: ignore[arg-type]
    comp = compare_with_ideal(arm, arm.pose("middle"))  # type: ignore[arg-type, attr-defined]
    for draw, audit, count in (
        (workspace_figure, ws, 3),
        (trajectory_figure, traj, 1),
        (comparison_figure, comp, 3),
    ):
        fig = draw(audit)  # type: ignore[operator]
        assert isinstance(fig, Figure) and len(fig.axes) == count
        mine = Figure(figsize=(12, 8))
        axes = mine.subplots(2, 3).ravel()
        given = axes[0] if count == 1 else list(axes[3:])
        assert draw(audit, ax=given) is mine  # type: ignore[operator]
        assert len(mine.axes) == 6  # nothing added: it drew into the given axes
        drawn = [axes[0]] if count == 1 else axes[3:]
        assert all(a.has_data() for a in drawn)
        assert not any(a.has_data() for a in (axes[1:3] if count == 1 else axes[:3]))
        path = tmp_path / f"{draw.__name__}.png"
        assert draw(audit, path) is not None  # type: ignore[operator]
        with Image.open(path) as image:
            assert image.format == "PNG" and image.size[0] > 500
    with pytest.raises(ValueError, match="needs 3 axes"):
        workspace_figure(ws, ax=[axes[0]])


@pytest.mark.slow
@pytest.mark.parametrize("failures", [1, 2])
def test_the_workspace_figure_says_how_many_joints_are_locked(planar: object, failures) -> None:
    """Two locked joints: no title or label speaks of a single failure, a joint's failure or
    a Givens design (the efficiency's reference is then only an upper bound)."""
    ws = audit_workspace(planar, 64, failures=failures, seed=1)  # type: ignore[arg-type]
    fig = workspace_figure(ws)
    texts = [a.get_title() for a in fig.axes] + [a.get_xlabel() for a in fig.axes]
    texts += [t.get_text() for a in fig.axes if a.get_legend() for t in a.get_legend().texts]
    single = ("single failure", "Which joint's", "Givens", "min_f", "ideal")
    if failures == 1:
        assert all(any(word in t for t in texts) for word in single)
    else:
        assert not any(word in t for t in texts for word in single), texts
        assert "What is left after the worst failure of 2 joints" in texts
        assert any("upper bound" in t for t in texts)


def test_importing_ftarm_picks_no_backend_and_commands_keep_print_options(tmp_path: Path) -> None:
    code = (
        "import sys, matplotlib, ftarm, ftarm.audit.figures, ftarm.cli\n"
        "before = matplotlib.rcParams._get_backend_or_none()\n"
        "import numpy as np\n"
        "opts = np.get_printoptions()\n"
        "from ftarm.cli import main\n"
        "main(['design', '2', '3'])\n"
        "main(['audit', 'planar_3r'])\n"
        "main(['audit', 'planar_4r', '--samples', '64', '--out', sys.argv[1]])\n"
        "assert np.get_printoptions() == opts, 'print options changed'\n"
        "assert matplotlib.rcParams._get_backend_or_none() == before, 'backend chosen'\n"
        "print('ok', before)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "ok None"


def test_cli_figures_are_still_written(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "compare", "planar_4r", "--out", str(tmp_path))
    assert code == 0, err
    with Image.open(tmp_path / "planar_4r_compare.png") as image:
        assert image.format == "PNG"
    assert np.isfinite(image.size).all()


@pytest.mark.parametrize("name", ["planar_4r", "panda"])
def test_no_two_labels_overlap_and_the_figures_are_filled(name: str) -> None:
    arm = load_arm(name)
    ws = audit_workspace(arm, 128, seed=3)
    traj = audit_trajectory(arm, arm.sample(16, seed=4))
    comp = compare_with_ideal(
        arm, arm.pose("ready") if "ready" in arm.poses else arm.pose("middle")
    )
    for fig in (workspace_figure(ws), trajectory_figure(traj), comparison_figure(comp)):
        assert_no_overlapping_labels(fig)
        assert_filled(fig, 0.9)
