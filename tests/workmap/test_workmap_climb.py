"""The map's climb (batched random steps per cell) and the polish that follows it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cli_helpers import assert_one_line_error, run

from ftarm.arm.arm import load_arm
from ftarm.cell.constraints import UNCONSTRAINED, Constraints, resolve
from ftarm.exceptions import InvalidInputError
from ftarm.workmap import Grid, fault_tolerance_map
from ftarm.workmap.binning import SampleTask, _Best, pose_scores, sample_chunk
from ftarm.workmap.climb import ClimbTask, _Climbs, climb_chunk
from ftarm.workmap.setup import _ACTIVE, MapSetup

#: A small block in front of the Panda: 2 x 2 x 2 cells of 5 cm.
BLOCK = [(0.4, 0.5), (-0.05, 0.05), (0.3, 0.4)]


def _setup(arm, constraints: Constraints, grid: Grid, seed: int = 0) -> MapSetup:  # type: ignore[no-untyped-def]
    active = resolve(arm, constraints)
    setup = MapSetup(arm, constraints, grid, "worst-case", 1, 100, None, 0.1, seed, active.margins)
    _ACTIVE.clear()
    _ACTIVE[id(setup)] = (setup, arm, active)
    return setup


def _climb(setup: MapSetup, samples: int = 4096) -> tuple[_Best, _Climbs, ClimbTask]:
    grid = setup.grid
    best = _Best(grid.count, 7)
    best.merge(sample_chunk(setup, SampleTask(0, 0, samples)))
    cells = np.arange(grid.count, dtype=np.int64)
    task = ClimbTask(0, cells, best.q[cells], best.scores[cells])
    climbs = _Climbs(grid.count, 7)
    climbs.merge(climb_chunk(setup, task))
    return best, climbs, task


def test_the_climb_only_gains_and_its_poses_are_what_it_says() -> None:
    """Every climbed pose is within the limits, puts the tip in its cube, scores what the
    kernels measure there from scratch, and beats (or equals) the cell's best sample."""
    arm = load_arm("panda", task="position")
    grid = Grid.over(BLOCK, 0.05)
    setup = _setup(arm, UNCONSTRAINED, grid)
    best, climbs, _ = _climb(setup)
    sampled = np.isfinite(best.scores[:, 0])
    assert sampled.any()
    assert np.all(climbs.scores[sampled] >= best.scores[sampled, 0])
    assert np.mean(climbs.scores[sampled] > best.scores[sampled, 0]) > 0.5  # it does climb
    for cell in np.flatnonzero(np.isfinite(climbs.scores)):
        q = climbs.q[cell]
        arm.check_q(q)
        R, p = arm.tip_pose(q)
        assert grid.locate(p[None])[0] == cell
        again = pose_scores(arm, setup, q[None], R[None])[0]
        assert again == pytest.approx(climbs.scores[cell], abs=1e-12)


def test_the_climb_is_a_pure_function_of_its_task() -> None:
    arm = load_arm("panda", task="position")
    setup = _setup(arm, UNCONSTRAINED, Grid.over(BLOCK, 0.05))
    _, first, task = _climb(setup)
    again = climb_chunk(setup, task)
    assert np.array_equal(again.scores[: len(task.cells)], first.scores[task.cells])
    other = climb_chunk(_setup(arm, UNCONSTRAINED, setup.grid, seed=1), task)
    assert not np.array_equal(other.scores, again.scores)  # the seed drives the steps


def test_a_climbed_pose_keeps_the_clearance() -> None:
    """With collisions on, every pose the climb accepts passes the clearance check."""
    arm = load_arm("panda", task="position")
    constraints = Constraints(clearance=0.05)
    grid = Grid.over([(0.3, 0.4), (-0.05, 0.05), (0.1, 0.2)], 0.05)  # near the table
    setup = _setup(arm, constraints, grid)
    active = resolve(arm, constraints)
    _, climbs, _ = _climb(setup, samples=1 << 15)
    usable = np.flatnonzero(np.isfinite(climbs.scores))
    assert usable.size
    for cell in usable:
        assert active.passes(climbs.q[cell])


def test_the_polish_only_improves_on_the_climb() -> None:
    arm = load_arm("panda", task="position")
    climbed = fault_tolerance_map(
        arm, region=BLOCK, constraints=UNCONSTRAINED, samples=4096, polish_cells=0
    )
    polished = fault_tolerance_map(
        arm, region=BLOCK, constraints=UNCONSTRAINED, samples=4096, polish_cells=8
    )
    some = fault_tolerance_map(
        arm, region=BLOCK, constraints=UNCONSTRAINED, samples=4096, polish_cells=2
    )
    assert np.array_equal(climbed.reachable, polished.reachable)
    r = climbed.reachable
    assert np.all(polished.value[r] >= climbed.value[r])
    assert np.all(some.value[r] >= climbed.value[r])
    # two cells polished: the two best climbed ones (the others keep their climbed value)
    order = np.argsort(-np.where(r, climbed.value, -np.inf), kind="stable")
    rest = order[2:][r[order[2:]]]
    assert np.allclose(some.value[rest], climbed.value[rest], rtol=0, atol=1e-12)


@pytest.mark.parametrize("bad", [-1, 1.5, True])
def test_a_bad_polish_count_is_refused(bad: object) -> None:
    arm = load_arm("panda", task="position")
    with pytest.raises(InvalidInputError, match="cells to polish"):
        fault_tolerance_map(arm, region=BLOCK, polish_cells=bad)  # type: ignore[arg-type]


def test_the_command_line_refuses_a_negative_polish(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    status, _, err = run(
        capsys, "map", "panda", "--task", "position", "--polish", "-1", "--out", str(out)
    )
    assert status == 2, err
    assert_one_line_error(err.splitlines()[-1])
    assert "--polish, the number of cells to polish, must be" in err and not out.exists()
