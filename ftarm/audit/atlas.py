"""The fault-tolerance atlas: every registry arm, in every task space that makes sense for it.

For each arm and task: the ideal bound, the best worst case found by the pose search and the
pose, the best index, the efficiency, the critical joint at the best pose, the workspace
median, and at the best pose the free-swinging worst case and the tool speed healthy and after
the worst lock (:mod:`ftarm.failure.modes`). Each row is one chunk of :mod:`ftarm.executor`,
so the atlas can be computed on a Dask cluster with the same answer. ``ftarm atlas`` writes
``docs/atlas.md``; ``ftarm atlas --check`` (and a test) fails when the committed file is stale.
Everything is seeded, so the table is reproducible.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ftarm._version import __version__
from ftarm.arm.arm import Arm, load_arm
from ftarm.arm.portable import PortableArm, as_arm, ship
from ftarm.arm.registry import registry, robots_dir
from ftarm.arm.structure import STRUCTURE_RTOL, STRUCTURE_SAMPLES, structural_check
from ftarm.audit.audit import audit_workspace
from ftarm.executor import Executor, resolve
from ftarm.search.optimize import optimize_pose
from ftarm.synthesis.builder import COVERED

#: Work per arm and task: search effort (unitless) per objective, and workspace samples.
ATLAS_EFFORT = 0.5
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
        min_distance: Clearance at the best pose on the exact meshes [m] (``None``: no
            collision geometry).
        closest_pair: The closest pair at the best pose, ``"a / b"`` (``""``: none).
        structurally_intolerant: Joints whose failure leaves the task singular at every pose
            (:mod:`ftarm.arm.structure`).
        structural_explanation: Why the worst case is 0 at every pose, or ``None``.
        free_worst_case: At the best pose, the smallest :math:`\\sigma_m(\\tilde J_f)` over the
            joints when one swings free (unitless, :mod:`ftarm.failure.modes`); ``None``
            without a best pose or without inertias (``modes_note`` says which).
        speed_healthy: At the best pose, the tool speed the healthy arm guarantees in every
            direction (the velocity zonotope's inradius of the linear rows) [m/s]; ``None``
            without a best pose or without velocity limits.
        speed_after_lock: The same after the worst single lock [m/s].
        modes_note: Why a failure-mode cell is empty (``""``: none is).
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
    min_distance: float | None = None
    closest_pair: str = ""
    structurally_intolerant: tuple[str, ...] = ()
    structural_explanation: str | None = None
    free_worst_case: float | None = None
    speed_healthy: float | None = None
    speed_after_lock: float | None = None
    modes_note: str = ""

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
    structure = ws.structure if ws.structure is not None else structural_check(arm)
    if structure.fatal:  # every pose has worst case 0: no pose is better, no search is run
        if ws.ideal == 0:
            critical = "any (not redundant)"
        elif structure.intolerant:
            critical = " ".join(structure.structurally_intolerant) + " (structural)"
        else:
            critical = "any (never spans the task)"
        return AtlasRow(
            robot=name,
            task=task,
            m=arm.m,
            n=arm.n,
            length=arm.length,
            ideal=ws.ideal,
            best_worst_case=0.0,
            best_q=(),
            critical_joint=critical,
            efficiency=0.0,
            best_index=0.0,
            workspace_median=ws.worst_case_distribution.median,
            structurally_intolerant=structure.structurally_intolerant,
            structural_explanation=structure.explanation if structure.intolerant else None,
            modes_note="no best pose",
        )
    best = optimize_pose(arm, objective="worst-case", effort=ATLAS_EFFORT, seed=ATLAS_SEED)
    ft = best.measures
    best_index = optimize_pose(arm, objective="index", effort=ATLAS_EFFORT, seed=ATLAS_SEED).value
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
        min_distance=best.cell["min_distance"],
        closest_pair=" / ".join(best.cell["closest_pair"] or ()),
        **failure_modes_at(arm, best.q),
    )


def failure_modes_at(arm: Arm, q: Any) -> dict[str, Any]:
    """The failure-mode fields of a row at ``q``: the free-swinging worst case and the tool
    speed healthy and after the worst lock, each ``None`` with a reason in ``modes_note``
    when the description lacks inertias or velocity limits (the values are
    :func:`ftarm.failure.modes.audit_failure_mode`'s)."""
    from ftarm.arm.dynamics import check_inertias, column_scales, inertia_matrix
    from ftarm.arm.model import velocity_limits
    from ftarm.exceptions import ModelError
    from ftarm.failure.modes import audit_failure_mode
    from ftarm.measures.free_swinging import free_swinging_sigma_min, scaled_inertia

    out: dict[str, Any] = {}
    notes = []
    M = inertia_matrix(arm, q)
    try:
        check_inertias(arm, M)
    except ModelError:
        notes.append("no inertias")
    else:
        free = free_swinging_sigma_min(arm.jacobian(q), scaled_inertia(M, column_scales(arm)))
        out["free_worst_case"] = float(np.min(free))
    try:
        velocity_limits(arm.kin)
    except ModelError:
        notes.append("no velocity limits")
    else:
        locked = audit_failure_mode(arm, q, "locked", within_limits=False)
        out["speed_healthy"] = locked.healthy.linear
        out["speed_after_lock"] = locked.worst_capacity().linear
    return {**out, "modes_note": ", ".join(notes)}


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


#: The synthesised arms of the atlas, ``(task, joints)``: the README's table of cases, each built by
#: ``ftarm synthesize --task TASK --joints N`` (seed :data:`ATLAS_SEED`).
SYNTHESIZED: tuple[tuple[str, int], ...] = COVERED


@dataclass(frozen=True)
class SynthesizedRow:
    """A synthesised arm, measured like the registry arms.

    Attributes:
        row: The same measures as a registry arm's row (``robot`` is ``synth TASK N``).
        nominal_efficiency: Efficiency at the nominal pose the arm was built for.
        attainable: Whether revolute joints reach efficiency 1 for this task and size.
        neighbourhood_radius: Radius [rad] about the nominal pose with efficiency >= 0.9.
    """

    row: AtlasRow
    nominal_efficiency: float
    attainable: bool
    neighbourhood_radius: float

    def to_dict(self) -> dict[str, Any]:
        """JSON form: the row's keys and the three of the synthesis."""
        return {
            **self.row.to_dict(),
            "nominal_efficiency": self.nominal_efficiency,
            "attainable": self.attainable,
            "neighbourhood_radius": self.neighbourhood_radius,
        }


def synthesized_row(task: str, n: int) -> SynthesizedRow:
    """Synthesise, write and load back one arm, then measure it as a registry arm."""
    import tempfile
    from pathlib import Path

    from ftarm.synthesis.builder import synthesize
    from ftarm.synthesis.writer import write_arm

    arm = synthesize(task, n, seed=ATLAS_SEED)
    with tempfile.TemporaryDirectory(prefix="ftarm-atlas-") as tmp:
        paths = write_arm(arm, Path(tmp) / "arm", command=f"ftarm synthesize {task} {n}")
        row = row_of(load_arm(str(paths["toml"])), f"synth {task} {n}", task)
    return SynthesizedRow(row, arm.efficiency, arm.attainable, arm.neighbourhood_radius)


def synthesized_rows(progress: Callable[[str], None] | None = None) -> list[SynthesizedRow]:
    """Every arm of :data:`SYNTHESIZED`, in order."""
    out = []
    for task, n in SYNTHESIZED:
        if progress is not None:
            progress(f"synth {task} {n}")
        out.append(synthesized_row(task, n))
    return out


def synthesized_line(s: SynthesizedRow) -> str:
    """The row of the table of synthesised arms."""
    r = s.row
    return (
        f"| {r.robot} | {r.task} | {r.m} | {r.n} | {_g(r.length)} | {_g(r.ideal)} | "
        f"{s.nominal_efficiency:.4f} | {'yes' if s.attainable else 'no'} | "
        f"{_g(r.best_index)} | {r.efficiency:.3f} | {_g(r.workspace_median)} | "
        f"{s.neighbourhood_radius:.3f} |"
    )


def _synthesized_section(synthesized: list[SynthesizedRow]) -> list[str]:
    return [
        "## Synthesised arms",
        "",
        "Arms built by `ftarm synthesize --task TASK --joints N` (seed 0, reach 1 m) to be",
        "optimally fault tolerant at their nominal pose q = 0, written as URDFs and loaded back,",
        "then measured as above. **efficiency at nominal** is theirs by construction (1 where",
        "revolute joints can reach the bound; the 6-D task with 7 joints cannot, docs/theory.md",
        "section 5); the searched columns are the same constrained searches as for the registry",
        "arms; the neighbourhood is the radius [rad] about the nominal pose within which the",
        "efficiency stays at least 0.9.",
        "",
        "| arm | task | m | n | L [m] | ideal | efficiency at nominal | attainable | best index | "
        "efficiency | workspace median | neighbourhood [rad] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        *[synthesized_line(s) for s in synthesized],
        "",
    ]


def registry_digest() -> str:
    """Hash of the registry files and the atlas parameters: the atlas is stale if it changes."""
    h = hashlib.sha256()
    for path in sorted(robots_dir().rglob("*")):
        if path.is_file() and path.suffix in (".toml", ".urdf"):
            h.update(path.relative_to(robots_dir()).as_posix().encode())
            h.update(path.read_bytes())
    h.update(f"{ATLAS_EFFORT} {ATLAS_SAMPLES} {ATLAS_SEED} {_constraints_note()}".encode())
    return h.hexdigest()[:16]


def _constraints_note() -> str:
    from ftarm.defaults import DEFAULT_CLEARANCE, LIMIT_MARGIN_CAP, LIMIT_MARGIN_SHARE

    return (
        f"{DEFAULT_CLEARANCE * 1e3:g} mm clear of the arm itself and of its default cell, every "
        f"joint {100 * LIMIT_MARGIN_SHARE:g} % of its range (at most {LIMIT_MARGIN_CAP:g} rad) "
        "inside its limits"
    )


def _g(value: float) -> str:
    return "0" if value == 0 else f"{value:.4g}"


def row_line(r: AtlasRow) -> str:
    """The row of the main table."""
    return (
        f"| {r.robot} | {r.task} | {r.m} | {r.n} | {_g(r.length)} | {_g(r.ideal)} | "
        f"{_g(r.best_worst_case)} | {_g(r.best_index)} | {r.efficiency:.3f} | "
        f"{r.critical_joint} | {_g(r.workspace_median)} |"
    )


def _cell(value: float | None) -> str:
    return "" if value is None else _g(value)


def modes_line(r: AtlasRow) -> str:
    """The row of the table of failure modes at the best pose."""
    return (
        f"| {r.robot} | {r.task} | {_cell(r.free_worst_case)} | {_cell(r.speed_healthy)} | "
        f"{_cell(r.speed_after_lock)} | {r.modes_note} |"
    )


def _modes_section(rows: list[AtlasRow]) -> list[str]:
    return [
        "## Failure modes at the best pose",
        "",
        "At each row's best pose (above), what is left when a joint fails otherwise than by",
        "locking, and the tool speed in physical units (`ftarm audit ROBOT --q ... --failure",
        "MODE`; docs/theory.md section 11):",
        "",
        "- **free-swinging worst case**: the smallest `σ_m(J~_f)` over the joints when one",
        "  loses its torque and swings (`J~_f = J_a - J_f M_ff^-1 M_fa`, M from the URDF's",
        "  inertias; unitless, task rows divided by L as above). A free last joint whose link",
        "  is balanced about its axis cannot turn the tool about that axis: 0 for a pose task;",
        "- **tool speed**: the speed guaranteed in every direction, the inradius of the velocity",
        "  zonotope `{J q̇ : |q̇_i| <= v_i}` of the linear rows with the URDF's velocity",
        "  limits [m/s], healthy and after the worst single lock.",
        "",
        "An empty cell says why: the description has no inertias or no velocity limits, or the",
        "row has no best pose.",
        "",
        "| robot | task | free-swinging worst case | tool speed, healthy [m/s] | "
        "after the worst lock [m/s] | empty because |",
        "| --- | --- | --- | --- | --- | --- |",
        *[modes_line(r) for r in rows],
        "",
    ]


def pose_line(r: AtlasRow) -> str:
    """The row of the table of best poses."""
    if r.structurally_intolerant:
        joints = ", ".join(r.structurally_intolerant)
        return f"| {r.robot} | {r.task} | any pose: structurally intolerant to {joints} |"
    if not r.best_q and r.ideal > 0:
        return f"| {r.robot} | {r.task} | any pose: the arm never spans this task |"
    if not r.best_q:
        return f"| {r.robot} | {r.task} | any pose: not redundant for this task |"
    q = ", ".join(f"{v:.3f}" for v in r.best_q)
    clear = (
        "no collision geometry"
        if r.min_distance is None
        else (f"{r.min_distance * 1e3:.1f} ({r.closest_pair})")
    )
    return f"| {r.robot} | {r.task} | [{q}] | {clear} |"


def render(rows: list[AtlasRow], synthesized: list[SynthesizedRow] | None = None) -> str:
    """The markdown page (with the section of synthesised arms when they are given)."""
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
        "A worst case of 0 means the arm is not redundant for that task, or that its",
        "architecture cannot survive some failure (structurally intolerant joints, below): that",
        "failure leaves it unable to move in some direction at every pose.",
        "",
        "Every search is the constrained one of `ftarm optimize`: only poses a real cell can use",
        f"count ({_constraints_note()}).",
        "The price of the cell for the Panda's pose task is in the README",
        "(`ftarm optimize panda --no-collisions`).",
        "",
        f"Reproduce: `ftarm atlas --force` (ftarm {__version__}; search effort {ATLAS_EFFORT} per",
        f"objective, {ATLAS_SAMPLES} workspace samples, seed {ATLAS_SEED}). "
        f"Registry digest `{registry_digest()}`.",
        "",
        "| robot | task | m | n | L [m] | ideal | best worst case | best index | efficiency | "
        "critical joints | workspace median |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        *[row_line(r) for r in rows],
        "",
        "## Structurally intolerant joints",
        "",
        "Joints whose failure leaves the task singular at every pose, whatever the redundancy",
        f"(`ftarm.arm.structure`: ᶠσ_m over {STRUCTURE_SAMPLES} Sobol poses stays at most "
        f"{_g(STRUCTURE_RTOL).replace('e-0', 'e-')} σ_1).",
        "No pose search can help them; the search reports 0 at once.",
        "",
        *_structural_lines(rows),
        "",
        *(_synthesized_section(synthesized) if synthesized else []),
        *_modes_section(rows),
        "## Best poses",
        "",
        "One best pose per row: at a max-min optimum other poses often do as well (symmetries,",
        "self-motion), so `--check` compares the values above, not these poses.",
        "",
        "Joint values [rad, or m for prismatic joints] in the arm's joint order "
        "(`ftarm robots`, `ftarm audit ROBOT --q ...`).",
        "",
        "The clearance is the smallest distance at that pose on the exact collision meshes [mm],",
        "and the pair it is between.",
        "",
        "| robot | task | q | clearance [mm] |",
        "| --- | --- | --- | --- |",
        *[pose_line(r) for r in rows],
        "",
    ]
    return "\n".join(lines)


def _structural_lines(rows: list[AtlasRow]) -> list[str]:
    found = [r for r in rows if r.structurally_intolerant]
    if not found:
        return ["None in this registry."]
    out = ["| robot | task | joints | why |", "| --- | --- | --- | --- |"]
    for r in found:
        joints = ", ".join(r.structurally_intolerant)
        out.append(f"| {r.robot} | {r.task} | {joints} | {r.structural_explanation} |")
    return out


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


def _committed_modes(committed: str) -> dict[tuple[str, str], list[float | None]]:
    out: dict[tuple[str, str], list[float | None]] = {}
    for line in committed.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 6:
            continue
        try:
            out[(cells[0], cells[1])] = [float(c) if c else None for c in cells[2:5]]
        except ValueError:
            continue
    return out


def _same(old: list[float | None], new: list[float | None], atol: float) -> bool:
    return all(
        (a is None and b is None)
        or (a is not None and b is not None and bool(np.isclose(a, b, rtol=CHECK_RTOL, atol=atol)))
        for a, b in zip(old, new, strict=True)
    )


def _committed_synthesized(committed: str) -> dict[tuple[str, str], list[float]]:
    out = {}
    for line in committed.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 12 or not cells[0].startswith("synth "):
            continue
        try:
            out[(cells[0], cells[1])] = [float(cells[i]) for i in (5, 6, 8, 9, 10, 11)]
        except ValueError:
            continue
    return out


def stale_lines(
    committed: str, rows: list[AtlasRow], synthesized: list[SynthesizedRow] | None = None
) -> list[str]:
    """What in ``committed`` disagrees with ``rows`` (and ``synthesized``): missing rows,
    values off by more than :data:`CHECK_RTOL`, or a different registry digest."""
    missing = _stale_synthesized(committed, synthesized or [])
    table = _committed_values(committed)
    if registry_digest() not in committed:
        missing.append(f"registry digest {registry_digest()} (the registry changed)")
    for r in rows:
        new = [r.ideal, r.best_worst_case, r.best_index, r.efficiency, r.workspace_median]
        old = table.get((r.robot, r.task))
        if old is None or not np.allclose(old, new, rtol=CHECK_RTOL, atol=1e-4):
            missing.append(row_line(r))
    modes = _committed_modes(committed)
    for r in rows:
        old_modes = modes.get((r.robot, r.task))
        new_modes = [r.free_worst_case, r.speed_healthy, r.speed_after_lock]
        if old_modes is None or not _same(old_modes, new_modes, 1e-4):
            missing.append(modes_line(r))
    return missing


def _stale_synthesized(committed: str, synthesized: list[SynthesizedRow]) -> list[str]:
    table = _committed_synthesized(committed)
    out = []
    for s in synthesized:
        r = s.row
        new = [
            r.ideal,
            s.nominal_efficiency,
            r.best_index,
            r.efficiency,
            r.workspace_median,
            s.neighbourhood_radius,
        ]
        old = table.get((r.robot, r.task))
        if old is None or not np.allclose(old, new, rtol=CHECK_RTOL, atol=2e-3):
            out.append(synthesized_line(s))
    return out


def best_pose_summary(
    rows: list[AtlasRow], synthesized: list[SynthesizedRow] | None = None
) -> dict[str, Any]:
    """JSON form of the whole atlas (``synthesized`` only when those rows were computed)."""
    out = {
        "version": __version__,
        "digest": registry_digest(),
        "rows": [r.to_dict() for r in rows],
        "efficiency_median": float(np.median([r.efficiency for r in rows])) if rows else 0.0,
    }
    if synthesized is not None:
        out["synthesized"] = [s.to_dict() for s in synthesized]
    return out
