"""The fault-tolerance atlas: every registry arm, in every task space that makes sense for it.

For each arm and task: the ideal bound, the best worst case found by the pose search and the
pose, the best index, the efficiency, the critical joint at the best pose, and the workspace
median. Each row is one chunk of :mod:`ftarm.executor`, so the atlas can be computed on a
Dask cluster with the same answer. ``ftarm atlas`` writes ``docs/atlas.md``;
``ftarm atlas --check`` (and a test) fails when the committed file is stale. Everything is
seeded, so the table is reproducible.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ftarm import __version__
from ftarm.arm import Arm, load_arm
from ftarm.audit import audit_workspace
from ftarm.executor import Executor, resolve
from ftarm.optimize import optimize_pose
from ftarm.portable import PortableArm, as_arm, ship
from ftarm.registry import registry, robots_dir

#: Work per arm and task: search budget [s] per objective, and workspace samples.
ATLAS_BUDGET = 0.5
ATLAS_SAMPLES = 4096
ATLAS_SEED = 0


@dataclass(frozen=True)
class AtlasRow:
    """One arm in one task space.

    Attributes:
        robot: Registry name.
        task: Task space name.
        m: Task dimension.
        n: Joints.
        length: Characteristic length [m].
        ideal: ``sqrt((n - m) / n)``.
        best_worst_case: Best worst-case locked dexterity found (unitless).
        best_q: The pose of ``best_worst_case`` [rad or m].
        critical_joint: The joints whose failure is worst at that pose (at a max-min optimum
            several usually tie: every joint within 1e-6 of the minimum, space-separated).
        efficiency: ``best_index / ideal``.
        best_index: Best index found by a search on the index itself.
        workspace_median: Median worst case over Sobol samples within the limits.
    """

    robot: str
    task: str
    m: int
    n: int
    length: float
    ideal: float
    best_worst_case: float
    best_q: tuple[float, ...]
    critical_joint: str
    efficiency: float
    best_index: float
    workspace_median: float

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def tasks_for(name: str) -> tuple[str, ...]:
    """The task spaces that make sense for a registry arm."""
    spec = registry()[name]
    if spec.task.startswith("planar"):
        return ("planar",)
    if len(spec.joints) >= 6:
        return ("pose", "position")
    return ("position",)


def atlas_row(name: str, task: str) -> AtlasRow:
    """Compute one row (search on worst case and on index, and a workspace audit)."""
    return row_of(load_arm(name, task=task), name, task)


@dataclass(frozen=True)
class AtlasJob:
    """One row to compute: the arm (itself, or portable for another process) and its names.

    Attributes:
        arm: The arm in the row's task space.
        robot: Registry name.
        task: Task space name.
    """

    arm: Arm | PortableArm
    robot: str
    task: str

    def describe(self) -> str:
        """``"panda pose"``."""
        return f"{self.robot} {self.task}"


def atlas_chunk(_: None, job: AtlasJob) -> AtlasRow:
    """Compute one row where an executor placed it: a pure function of the job."""
    return row_of(as_arm(job.arm), job.robot, job.task)


def row_of(arm: Arm, name: str, task: str) -> AtlasRow:
    """The row of ``arm`` (loaded in ``task``), named ``name``."""
    ws = audit_workspace(arm, ATLAS_SAMPLES, seed=ATLAS_SEED)
    if ws.ideal == 0:  # not redundant: every pose has worst case 0, no pose is better
        return AtlasRow(
            robot=name,
            task=task,
            m=arm.m,
            n=arm.n,
            length=arm.length,
            ideal=0.0,
            best_worst_case=0.0,
            best_q=(),
            critical_joint="any (not redundant)",
            efficiency=0.0,
            best_index=0.0,
            workspace_median=0.0,
        )
    best = optimize_pose(arm, objective="worst-case", budget=ATLAS_BUDGET, seed=ATLAS_SEED)
    ft = best.measures
    best_index = optimize_pose(arm, objective="index", budget=ATLAS_BUDGET, seed=ATLAS_SEED).value
    tied = np.flatnonzero(ft.locked_sigma_min <= best.value + 1e-6 * max(1.0, best.value))
    return AtlasRow(
        robot=name,
        task=task,
        m=arm.m,
        n=arm.n,
        length=arm.length,
        ideal=ft.ideal,
        best_worst_case=best.value,
        best_q=tuple(float(v) for v in best.q),
        critical_joint=" ".join(arm.joint_names[j] for j in tied),
        efficiency=float(best_index) / ft.ideal,
        best_index=float(best_index),
        workspace_median=ws.worst_case_distribution.median,
    )


def atlas_rows(
    names: Iterable[str] | None = None,
    progress: Callable[[str], None] | None = None,
    *,
    executor: Executor | None = None,
) -> list[AtlasRow]:
    """All rows, in registry order (or for the given arms only).

    Args:
        names: Registry arms (default: all).
        progress: Called with ``"NAME TASK"`` as each row is done (in any order).
        executor: Where the rows are computed (:mod:`ftarm.executor`); default this process.
            Each row is one chunk; the rows come back in registry order.
    """
    run = resolve(executor)
    jobs = [
        AtlasJob(ship(load_arm(name, task=task), run.in_process), name, task)
        for name in (names if names is not None else registry())
        for task in tasks_for(name)
    ]
    rows: list[AtlasRow] = []
    run.run(
        atlas_chunk,
        None,
        jobs,
        lambda _, row: rows.append(row),
        describe=AtlasJob.describe,
        progress=None if progress is None else (lambda i: progress(jobs[i].describe())),
    )
    return rows


def registry_digest() -> str:
    """Hash of the registry files and the atlas parameters: the atlas is stale if it changes."""
    h = hashlib.sha256()
    for path in sorted(robots_dir().rglob("*")):
        if path.is_file() and path.suffix in (".toml", ".urdf"):
            h.update(path.relative_to(robots_dir()).as_posix().encode())
            h.update(path.read_bytes())
    h.update(f"{ATLAS_BUDGET} {ATLAS_SAMPLES} {ATLAS_SEED}".encode())
    return h.hexdigest()[:16]


def _g(value: float) -> str:
    return "0" if value == 0 else f"{value:.4g}"


def row_line(r: AtlasRow) -> str:
    """The row of the main table."""
    return (
        f"| {r.robot} | {r.task} | {r.m} | {r.n} | {_g(r.length)} | {_g(r.ideal)} | "
        f"{_g(r.best_worst_case)} | {_g(r.best_index)} | {r.efficiency:.3f} | "
        f"{r.critical_joint} | {_g(r.workspace_median)} |"
    )


def pose_line(r: AtlasRow) -> str:
    """The row of the table of best poses."""
    if not r.best_q:
        return f"| {r.robot} | {r.task} | any pose: not redundant for this task |"
    q = ", ".join(f"{v:.3f}" for v in r.best_q)
    return f"| {r.robot} | {r.task} | [{q}] |"


def render(rows: list[AtlasRow]) -> str:
    """The markdown page."""
    lines = [
        "# The fault-tolerance atlas",
        "",
        "Every arm of the registry, in each task space that makes sense for it: how much",
        "dexterity survives the worst single joint failure at the best pose ftarm finds, and",
        "how that compares with an ideal fault-tolerant design of the same size.",
        "",
        "- **ideal**: `sqrt((n - m) / n)`, the best index any arm of n joints can reach in an",
        "  m-dimensional task (docs/theory.md);",
        "- **best worst case**: the largest `min_f ᶠσ_m` found by `ftarm optimize` (unitless:",
        "  linear rows divided by L);",
        "- **best index**: the largest `min_f ᶠσ_m / σ_1` found by `ftarm optimize --objective",
        "  index`;",
        "- **efficiency**: best index over the ideal (1 = as good as an ideal design);",
        "- **critical joints**: the joints whose failure is the worst at the best pose (at a",
        "  max-min optimum several tie);",
        "- **workspace median**: the median worst case over Sobol poses within the limits.",
        "",
        "A worst case of 0 means the arm is not redundant for that task: any failure leaves it",
        "unable to move in some direction.",
        "",
        f"Reproduce: `ftarm atlas --force` (ftarm {__version__}; search budget {ATLAS_BUDGET} s "
        "per",
        f"objective, {ATLAS_SAMPLES} workspace samples, seed {ATLAS_SEED}). "
        f"Registry digest `{registry_digest()}`.",
        "",
        "| robot | task | m | n | L [m] | ideal | best worst case | best index | efficiency | "
        "critical joints | workspace median |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        *[row_line(r) for r in rows],
        "",
        "## Best poses",
        "",
        "One best pose per row: at a max-min optimum other poses often do as well (symmetries,",
        "self-motion), so `--check` compares the values above, not these poses.",
        "",
        "Joint values [rad, or m for prismatic joints] in the arm's joint order "
        "(`ftarm robots`, `ftarm audit ROBOT --q ...`).",
        "",
        "| robot | task | q |",
        "| --- | --- | --- |",
        *[pose_line(r) for r in rows],
        "",
    ]
    return "\n".join(lines)


#: Relative tolerance when checking a committed atlas (the search is seeded, but its last
#: digits follow the machine's rounding; the poses themselves are not unique at a max-min
#: optimum, so they are not compared).
CHECK_RTOL = 2e-3


def _committed_values(committed: str) -> dict[tuple[str, str], list[float]]:
    out = {}
    for line in committed.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 11:
            continue
        try:
            values = [float(cells[i]) for i in (5, 6, 7, 8, 10)]
        except ValueError:
            continue
        out[(cells[0], cells[1])] = values
    return out


def stale_lines(committed: str, rows: list[AtlasRow]) -> list[str]:
    """What in ``committed`` disagrees with ``rows``: missing rows, values off by more than
    :data:`CHECK_RTOL`, or a different registry digest."""
    table = _committed_values(committed)
    missing = []
    if registry_digest() not in committed:
        missing.append(f"registry digest {registry_digest()} (the registry changed)")
    for r in rows:
        new = [r.ideal, r.best_worst_case, r.best_index, r.efficiency, r.workspace_median]
        old = table.get((r.robot, r.task))
        if old is None or not np.allclose(old, new, rtol=CHECK_RTOL, atol=1e-4):
            missing.append(row_line(r))
    return missing


def best_pose_summary(rows: list[AtlasRow]) -> dict[str, Any]:
    """JSON form of the whole atlas."""
    return {
        "version": __version__,
        "digest": registry_digest(),
        "rows": [r.to_dict() for r in rows],
        "efficiency_median": float(np.median([r.efficiency for r in rows])) if rows else 0.0,
    }
