"""Audits of an arm's fault tolerance: at one pose, along a trajectory, over the workspace.

The arm layer gives Jacobians, :func:`ftarm.fault_tolerance` measures them; this module
adds what an engineer asks of a real arm: which joint is critical where, how the worst case is
distributed over the reachable joint space, and where along a motion the arm is weakest.
Workspace audits run in chunks, so memory stays bounded whatever the number of samples, and
the chunks can run on a Dask cluster (:mod:`ftarm.executor`) with the same answer.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.arm.portable import PortableArm, as_arm, ship
from ftarm.arm.structure import Structure, structural_check
from ftarm.cell.collision import Clearance, CollisionModel
from ftarm.cell.constraints import NOT_CHECKED
from ftarm.checks import is_count
from ftarm.defaults import DEFAULT_MAX_SAMPLES
from ftarm.exceptions import Allocation, InvalidInputError, NoFeasiblePoseError, SizeLimitError
from ftarm.executor import Chunk, Executor, plan_chunks, resolve
from ftarm.io.csv_table import read_csv_table
from ftarm.io.files import human_size
from ftarm.measures.locked import DEFAULT_MAX_SUBSETS, FaultTolerance, fault_tolerance

#: Percentiles reported by a workspace audit.
PERCENTILES = (0, 5, 25, 50, 75, 95, 100)

#: Bytes of results a workspace audit keeps per pose (worst case, index, critical subset).
_KEPT_PER_POSE = 24

#: Poses measured per chunk in workspace audits (bounds memory).
DEFAULT_CHUNK = 16_384

#: The name of a trajectory file's time column, unless the caller gives another.
TIME_COLUMN = "time"

#: Largest trajectory file read [bytes] (over a million steps of a 7-joint arm).
MAX_TRAJECTORY_BYTES = 128 * 2**20

ProgressCallback = Callable[[int], None]


@dataclass(frozen=True)
class PoseAudit:
    """Fault tolerance of an arm at one pose.

    Attributes:
        info: Identity keys (robot, tip, task, length, joint_names).
        q: The configuration [rad or m].
        measures: The measures of the task Jacobian at ``q``.
        jacobian: The task Jacobian (unitless), ``(m, n)``.
        clearance: The closest pair on the exact meshes, or ``None`` when not measured (the
            JSON form then says ``collisions: "not checked"``).
        structure: The structural test of the arm in its task (:mod:`ftarm.arm.structure`).
    """

    info: dict[str, Any]
    q: NDArray[np.float64]
    measures: FaultTolerance
    jacobian: NDArray[np.float64]
    clearance: Clearance | None = None
    structure: Structure | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON form: the identity keys, ``q``, ``jacobian``, the measures' keys, the
        structural finding and, when measured, the clearance keys (``min_distance``, ...);
        else ``collisions: "not checked"``."""
        out = {
            **self.info,
            "q": self.q.tolist(),
            "jacobian": self.jacobian.tolist(),
            **self.measures.to_dict(self.info["joint_names"]),
            "worst_case_physical": physical_units(self.info, float(self.measures.worst_case)),
            **_structure_keys(self.structure),
        }
        if self.clearance is not None:
            out.update(self.clearance.to_dict())
        else:
            out["collisions"] = NOT_CHECKED
        return out


def audit_pose(
    arm: Arm,
    q: ArrayLike,
    *,
    failures: int = 1,
    within_limits: bool = True,
    max_subsets: int = DEFAULT_MAX_SUBSETS,
    collisions: CollisionModel | None = None,
) -> PoseAudit:
    """Measure an arm's fault tolerance at one configuration.

    Args:
        arm: The arm and its task space.
        q: Configuration, one value per arm joint [rad or m].
        failures: Number of joints locked at once.
        within_limits: Refuse a configuration outside the joint limits.
        max_subsets: Cap on ``C(n, failures)``.
        collisions: Also report the closest pair of this collision model (exact meshes), e.g.
            :func:`ftarm.cell.collision.arm_collision_model` of the arm; ``None``: not checked.

    Returns:
        The :class:`PoseAudit`.
    """
    qv = arm.check_q(q, within_limits=within_limits)
    J = arm.jacobian(qv)
    return PoseAudit(
        info=arm.info(),
        q=qv,
        measures=fault_tolerance(J, failures, max_subsets=max_subsets),
        jacobian=J,
        clearance=None if collisions is None else collisions.check(qv),
        structure=structural_check(arm, method="direct"),  # one pose: no kernels to load
    )


def physical_units(info: dict[str, Any], value: float) -> dict[str, Any]:
    """A unitless singular value of the task of ``info`` (the identity keys of a result) in
    physical units (:meth:`ftarm.arm.tasks.TaskSpace.physical`)."""
    from ftarm.arm.tasks import resolve_task

    return resolve_task(",".join(info["task_rows"]), info["length"]).physical(value)


def _structure_keys(structure: Structure | None) -> dict[str, Any]:
    return {} if structure is None else structure.to_dict()


@dataclass(frozen=True)
class Distribution:
    """Percentiles of a sampled quantity.

    Attributes:
        percentiles: ``{p: value}`` for each of :data:`PERCENTILES`.
        mean: The mean.
    """

    percentiles: dict[int, float]
    mean: float

    @classmethod
    def of(cls, values: NDArray[np.float64]) -> Distribution:
        """Percentiles and mean of ``values``."""
        p = np.percentile(values, PERCENTILES)
        return cls({k: float(v) for k, v in zip(PERCENTILES, p, strict=True)}, float(values.mean()))

    @property
    def median(self) -> float:
        """The 50th percentile."""
        return self.percentiles[50]

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``{"p0": ..., "p5": ..., ..., "mean": ...}``."""
        return {**{f"p{k}": v for k, v in self.percentiles.items()}, "mean": self.mean}


@dataclass(frozen=True)
class WorkspaceAudit:
    """Fault tolerance over quasi-random poses within the joint limits.

    Attributes:
        info: Identity keys of the arm.
        samples: Number of poses measured.
        seed: Seed of the scrambled Sobol sequence.
        failures: Joints locked at once.
        threshold: Worst-case value (unitless) counted as acceptable.
        ideal: ``ideal_worst_case(m, n, failures)``.
        subsets: Locked subsets (joint indices), the order of ``critical_counts``.
        worst_case: Worst case at each pose, ``(samples,)``.
        index: Index at each pose, ``(samples,)``.
        critical: Index into ``subsets`` of the critical subset at each pose.
        drawn: Poses drawn; more than ``samples`` when only clear poses were measured.
        clearance: The clearance [m] a pose had to pass to be measured, or ``None``.
        structure: The structural test of the arm in its task (:mod:`ftarm.arm.structure`).
    """

    info: dict[str, Any]
    samples: int
    seed: int
    failures: int
    threshold: float
    ideal: float
    subsets: tuple[tuple[int, ...], ...]
    worst_case: NDArray[np.float64] = field(repr=False)
    index: NDArray[np.float64] = field(repr=False)
    critical: NDArray[np.int64] = field(repr=False)
    drawn: int = 0
    clearance: float | None = None
    structure: Structure | None = None

    @property
    def worst_case_distribution(self) -> Distribution:
        """Percentiles of the worst case."""
        return Distribution.of(self.worst_case)

    @property
    def index_distribution(self) -> Distribution:
        """Percentiles of the index."""
        return Distribution.of(self.index)

    @property
    def critical_counts(self) -> NDArray[np.int64]:
        """How many poses have each subset as the critical one."""
        return np.bincount(self.critical, minlength=len(self.subsets))

    @property
    def above_threshold(self) -> float:
        """Share of poses whose worst case exceeds the threshold, in [0, 1]."""
        return float(np.mean(self.worst_case > self.threshold))

    def subset_label(self, i: int) -> str:
        """Joint names of subset ``i``, joined with ``+``."""
        names = self.info["joint_names"]
        return "+".join(names[j] for j in self.subsets[i])

    def to_dict(self) -> dict[str, Any]:
        """JSON form (summary only; the per-pose values go to the CSV)."""
        counts = self.critical_counts
        return {
            **self.info,
            "m": len(self.info["task_rows"]),
            "n": len(self.info["joint_names"]),
            "samples": self.samples,
            "seed": self.seed,
            "failures": self.failures,
            "threshold": self.threshold,
            "ideal": self.ideal,
            "worst_case": self.worst_case_distribution.to_dict(),
            "index": self.index_distribution.to_dict(),
            "worst_case_median_physical": physical_units(
                self.info, self.worst_case_distribution.median
            ),
            "efficiency_median": self.index_distribution.median / self.ideal if self.ideal else 0.0,
            "above_threshold": self.above_threshold,
            "critical_counts": {self.subset_label(i): int(c) for i, c in enumerate(counts)},
            "critical_share": {
                self.subset_label(i): float(c) / self.samples for i, c in enumerate(counts)
            },
            "collision_free": None
            if self.clearance is None
            else {
                "clearance": self.clearance,
                "drawn": self.drawn,
                "rejected": self.drawn - self.samples,
                "rejected_share": (self.drawn - self.samples) / self.drawn,
            },
            **_structure_keys(self.structure),
        }


@dataclass(frozen=True)
class WorkspaceChunk:
    """What a workspace audit keeps of one chunk of poses (all that travels back from a worker).

    Attributes:
        worst_case: Worst case at each pose of the chunk (unitless).
        index: Index at each pose (unitless).
        critical: Index into the audit's ``subsets`` of the critical subset at each pose.
    """

    worst_case: NDArray[np.float64]
    index: NDArray[np.float64]
    critical: NDArray[np.integer[Any]]


@dataclass(frozen=True)
class WorkspaceTask:
    """The inputs of one chunk of a workspace audit (besides the arm).

    Attributes:
        chunk: Which Sobol points: ``[chunk.start, chunk.stop)`` of the sequence.
        seed: Seed of the Sobol scrambling.
        failures: Joints locked at once.
        max_subsets: Cap on ``C(n, failures)``.
    """

    chunk: Chunk
    seed: int
    failures: int
    max_subsets: int

    def describe(self) -> str:
        """``"poses 0-16383"``."""
        return self.chunk.describe("poses")


def workspace_points(arm: Arm, seed: int, chunk: Chunk) -> NDArray[np.float64]:
    """The Sobol configurations of one chunk ``(chunk.size, n)`` [rad or m]: points
    ``chunk.start`` to ``chunk.stop - 1`` of the scrambled sequence, within the limits."""
    from ftarm.arm.arm import SobolPoints

    return SobolPoints(arm.n, seed, chunk.start).draw(chunk.size, arm.kin.lower, arm.kin.upper)


def workspace_chunk(arm: Arm | PortableArm, task: WorkspaceTask) -> WorkspaceChunk:
    """Measure one chunk of a workspace audit: a pure function of the arm and the task."""
    here = as_arm(arm)
    Q = workspace_points(here, task.seed, task.chunk)
    ft = fault_tolerance(
        here.jacobians(Q, method="compiled"),
        task.failures,
        max_subsets=task.max_subsets,
        method="compiled",
        directions=False,
    )
    codes = np.argmin(ft.locked_sigma_min, axis=-1)
    return WorkspaceChunk(
        ft.worst_case, ft.index, codes.astype(np.min_scalar_type(len(ft.subsets)))
    )


#: Called in pose order with each chunk's configurations and what the audit keeps of it.
SampleSink = Callable[[NDArray[np.float64], WorkspaceChunk], None]


def check_workspace(
    arm: Arm,
    samples: int,
    threshold: float,
    failures: int,
    max_subsets: int,
    max_samples: int = DEFAULT_MAX_SAMPLES,
) -> None:
    """Validate the arguments of :func:`audit_workspace` before any work (or progress bar).

    Raises:
        InvalidInputError: for a sample count below 1, a non-finite threshold, or a bad
            ``failures`` (the message of :func:`fault_tolerance`).
        SizeLimitError: for more samples than ``max_samples``.
    """
    if samples < 1:
        raise InvalidInputError(f"`samples` must be at least 1, got {samples}", parameter="samples")
    if samples > max_samples:
        kept = samples * _KEPT_PER_POSE
        raise SizeLimitError(
            f"auditing {samples:,} poses keeps {human_size(kept)} of results, over the cap "
            f"of {max_samples:,} poses; raise `max_samples` if the machine can take it, or "
            "audit fewer poses",
            parameter="max_samples",
            value=samples,
            limit=max_samples,
        )
    if not math.isfinite(threshold):
        raise InvalidInputError(
            f"`threshold` must be a finite number, got {threshold}", parameter="threshold"
        )
    fault_tolerance(np.zeros((arm.m, arm.n)), failures, max_subsets=max_subsets)


def check_collision_free(
    arm: Arm, model: CollisionModel, clearance: float, tries: int = 4096
) -> None:
    """Check that some pose is ``clearance`` clear, before a ``clear_of`` workspace audit.

    Raises:
        NoFeasiblePoseError: when none of ``tries`` Sobol poses (seed 1) is clear.
    """
    from ftarm.arm.arm import SobolPoints

    points = SobolPoints(arm.n, 1)
    for _ in range(0, tries, 64):
        if any(model.is_clear(q, clearance) for q in points.draw(64, arm.kin.lower, arm.kin.upper)):
            return
    raise NoFeasiblePoseError(
        f"no sampled pose of {arm.name} is {clearance:g} m clear of itself and its cell "
        f"(tested {tries} poses); check the cell's obstacles against the arm's base, or lower "
        "the clearance",
        tried=tries,
        clearance=clearance,
    )


def audit_workspace(
    arm: Arm,
    samples: int,
    *,
    seed: int = 0,
    threshold: float = 0.1,
    failures: int = 1,
    chunk: int = DEFAULT_CHUNK,
    max_subsets: int = DEFAULT_MAX_SUBSETS,
    max_samples: int = DEFAULT_MAX_SAMPLES,
    progress: ProgressCallback | None = None,
    sink: SampleSink | None = None,
    executor: Executor | None = None,
    clear_of: CollisionModel | None = None,
    clearance: float = 0.0,
) -> WorkspaceAudit:
    """Measure fault tolerance over quasi-random (scrambled Sobol) poses within the limits.

    The poses are cut into chunks of ``chunk`` (the plan depends on ``samples`` and ``chunk``
    only); each chunk draws its own stretch of the Sobol sequence, so the answer is the same,
    bit for bit, whichever executor runs the chunks and in whatever order.

    Args:
        arm: The arm and its task space.
        samples: Number of poses, at least 1.
        seed: Seed of the Sobol scrambling.
        threshold: Worst-case value (unitless) counted as acceptable.
        failures: Joints locked at once.
        chunk: Poses measured at a time; memory grows with it, not with ``samples``.
        max_subsets: Cap on ``C(n, failures)``.
        max_samples: Cap on ``samples`` (the results keep 24 bytes per pose).
        progress: Called with the number of poses done after each chunk.
        sink: Called in pose order with each chunk's configurations and measures (e.g. to
            write a CSV).
        executor: Where the chunks run (:mod:`ftarm.executor`); default this process.
        clear_of: Keep only the poses that this collision model finds ``clearance`` apart
            (convex hulls, conservative; tested in this process as the chunks come back);
            the others count as rejected.
        clearance: The clearance of ``clear_of`` [m].

    Returns:
        The :class:`WorkspaceAudit`.

    Raises:
        NoFeasiblePoseError: when ``clear_of`` rejects every pose.
    """
    check_workspace(arm, samples, threshold, failures, max_subsets, max_samples)
    if not is_count(chunk, 1):
        raise InvalidInputError(f"the chunk size must be a positive integer, got {chunk!r}")
    shape = fault_tolerance(np.zeros((arm.m, arm.n)), failures, max_subsets=max_subsets)
    plan = plan_chunks(samples, int(chunk))
    per_pose = _KEPT_PER_POSE + 1  # and the mask of clear poses
    results = Allocation(
        f"the workspace audit's results: {samples:.3g} poses x {per_pose} bytes",
        float(samples) * per_pose,
        "ask for fewer `samples`",
        parameter="samples",
    )
    with results.guard():
        worst = np.empty(samples)
        index = np.empty(samples)
        critical = np.empty(samples, dtype=np.int64)
        keep = np.ones(samples, dtype=bool)

    def merge(i: int, part: WorkspaceChunk) -> None:
        c = plan[i]
        worst[c.start : c.stop] = part.worst_case
        index[c.start : c.stop] = part.index
        critical[c.start : c.stop] = part.critical
        if clear_of is None and sink is None:
            return
        Q = workspace_points(arm, seed, c)
        if clear_of is not None:
            clear = np.array([clear_of.is_clear(q, clearance) for q in Q], dtype=bool)
            keep[c.start : c.stop] = clear
            Q = Q[clear]
            part = WorkspaceChunk(part.worst_case[clear], part.index[clear], part.critical[clear])
        if sink is not None and len(Q):
            sink(Q, part)

    run = resolve(executor)
    run.run(
        workspace_chunk,
        ship(arm, run.in_process),
        [WorkspaceTask(c, seed, failures, max_subsets) for c in plan],
        merge,
        describe=WorkspaceTask.describe,
        progress=None if progress is None else (lambda i: progress(plan[i].size)),
        held=results,
    )
    if not keep.any():
        raise NoFeasiblePoseError(
            f"none of the {samples} sampled poses of {arm.name} is {clearance:g} m clear of "
            "itself and its cell; check the cell's obstacles against the arm's base",
            tried=samples,
            clearance=clearance,
        )
    worst, index, critical = worst[keep], index[keep], critical[keep]
    return WorkspaceAudit(
        info=arm.info(),
        samples=int(keep.sum()),
        seed=seed,
        failures=failures,
        threshold=threshold,
        ideal=shape.ideal,
        subsets=shape.subsets,
        worst_case=worst,
        index=index,
        critical=critical,
        drawn=samples,
        clearance=None if clear_of is None else clearance,
        structure=structural_check(arm),
    )


@dataclass(frozen=True)
class TrajectoryAudit:
    """Fault tolerance along a joint-space trajectory.

    Attributes:
        info: Identity keys of the arm.
        time: Time of each step [s] (the step number when the file has no time column).
        has_time: Whether ``time`` came from the file.
        Q: Configurations ``(steps, n)``.
        measures: Measures at every step (batch shape ``(steps,)``).
        clearances: The closest pair at every step (exact meshes), or ``None``.
        structure: The structural test of the arm in its task (:mod:`ftarm.arm.structure`).
    """

    info: dict[str, Any]
    time: NDArray[np.float64]
    has_time: bool
    Q: NDArray[np.float64]
    measures: FaultTolerance
    clearances: tuple[Clearance, ...] | None = None
    structure: Structure | None = None

    @property
    def weakest_step(self) -> int:
        """Index of the step with the smallest worst case."""
        return int(np.argmin(self.measures.worst_case))

    def to_dict(self) -> dict[str, Any]:
        """JSON form: per-step worst case and critical joint, and the weakest step."""
        ft = self.measures
        names = self.info["joint_names"]
        crit = np.argmin(ft.locked_sigma_min, axis=-1)
        labels = ["+".join(names[j] for j in ft.subsets[c]) for c in crit]
        w = self.weakest_step
        return {
            **self.info,
            "m": ft.m,
            "n": ft.n,
            "failures": ft.failures,
            "steps": len(self.time),
            "time": self.time.tolist(),
            "time_unit": "s" if self.has_time else "step",
            "worst_case": ft.worst_case.tolist(),
            "index": ft.index.tolist(),
            "critical_joint": labels,
            "weakest_step": w,
            "weakest_time": float(self.time[w]),
            "weakest_worst_case": float(ft.worst_case[w]),
            "weakest_worst_case_physical": physical_units(self.info, float(ft.worst_case[w])),
            "weakest_critical_joint": labels[w],
            "weakest_q": self.Q[w].tolist(),
            "ideal": ft.ideal,
            **self._clearance_dict(),
            **_structure_keys(self.structure),
        }

    def _clearance_dict(self) -> dict[str, Any]:
        if self.clearances is None:
            return {"collisions": NOT_CHECKED}
        if self.clearances[0].closest is None:
            return {}
        steps = [c.to_dict() for c in self.clearances]
        d = np.array([c.min_distance for c in self.clearances])
        k = int(np.argmin(d))
        return {
            "min_distance": [s["min_distance"] for s in steps],
            "closest_pair": [s["closest_pair"] for s in steps],
            "in_collision": [s["in_collision"] for s in steps],
            "closest_step": k,
            "closest_distance": float(d[k]),
            "closest_step_pair": steps[k]["closest_pair"],
            "colliding_steps": int(sum(s["in_collision"] for s in steps)),
        }


def read_trajectory(
    path: str | os.PathLike[str],
    joint_names: tuple[str, ...],
    *,
    time_column: str | None = TIME_COLUMN,
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Read a trajectory CSV: a header of joint names (any order), one row per time step.

    The column named ``time_column`` (if the file has one) gives the time [s]; every other
    column must be an arm joint. The time column is explicit: a joint is never taken for it,
    and an arm with a joint of that name needs another ``time_column``.

    Args:
        path: The CSV file (or a pipe), at most :data:`MAX_TRAJECTORY_BYTES`.
        joint_names: The arm's joints.
        time_column: The time column's name, or ``None`` for a file without one.

    Returns:
        ``(Q (steps, n) in joint_names order, time (steps,) or None)``.

    Raises:
        InvalidInputError: for a missing, unreadable or oversized file, a folder or device,
            text that is not UTF-8 or not CSV, missing or unknown columns, a joint named like
            the time column, non-numeric or non-finite cells, time going backwards, or no rows.
    """
    file = Path(path)
    table = read_csv_table(file, "trajectory", max_bytes=MAX_TRAJECTORY_BYTES)
    if time_column is not None and time_column in joint_names:
        raise InvalidInputError(
            f"the arm has a joint named {time_column!r}, the name of the time column, so the "
            "column would be ambiguous; name the time column otherwise (`time_column`)",
            parameter="time_column",
        )
    header = table.header
    _check_trajectory_header(file, header, joint_names, time_column)
    values = table.numbers(header)
    Q = values[:, [header.index(j) for j in joint_names]]
    if time_column is None or time_column not in header:
        return Q, None
    time = values[:, header.index(time_column)]
    back = np.flatnonzero(np.diff(time) < 0)
    if back.size:
        r = int(back[0]) + 1
        raise InvalidInputError(
            f"{table.where(r)}: time {time[r]:g} s comes after {time[r - 1]:g} s; the steps "
            "must be in time order"
        )
    return Q, time


def _check_trajectory_header(
    file: Path, header: list[str], joint_names: tuple[str, ...], time_column: str | None
) -> None:
    """Check that a trajectory's header names every joint once, and nothing but the time.

    Raises:
        InvalidInputError: for an unknown, missing or repeated column.
    """
    unknown = [h for h in header if h not in joint_names and h != time_column]
    if unknown:
        time_note = f" and optionally the time column {time_column!r}" if time_column else ""
        raise InvalidInputError(
            f"trajectory {file} has unknown column {unknown[0]!r}; columns must be the arm's "
            f"joints ({', '.join(joint_names)}){time_note}"
        )
    missing = [j for j in joint_names if j not in header]
    if missing:
        raise InvalidInputError(
            f"trajectory {file} has no column for joint {missing[0]!r}; "
            f"the header must name every joint: {', '.join(joint_names)}"
        )
    if len(set(header)) != len(header):
        raise InvalidInputError(f"trajectory {file} names a column twice")


def audit_trajectory(
    arm: Arm,
    Q: ArrayLike,
    time: ArrayLike | None = None,
    *,
    failures: int = 1,
    within_limits: bool = True,
    max_subsets: int = DEFAULT_MAX_SUBSETS,
    collisions: CollisionModel | None = None,
) -> TrajectoryAudit:
    """Measure fault tolerance at every step of a trajectory.

    Args:
        arm: The arm and its task space.
        Q: Configurations ``(steps, n)`` [rad or m].
        time: Time of each step [s]; default the step number.
        failures: Joints locked at once.
        within_limits: Refuse steps outside the joint limits.
        max_subsets: Cap on ``C(n, failures)``.
        collisions: Also report the closest pair of this collision model at every step.

    Returns:
        The :class:`TrajectoryAudit`.
    """
    Qa = arm.check_trajectory(Q, within_limits=within_limits)
    if len(Qa) == 0:
        raise InvalidInputError("a trajectory needs at least one step, got none")
    t = np.arange(len(Qa), dtype=float) if time is None else np.asarray(time, dtype=float)
    if t.shape != (len(Qa),):
        raise InvalidInputError(f"time must have one value per step ({len(Qa)}), got {t.shape}")
    ft = fault_tolerance(arm.jacobians(Qa), failures, max_subsets=max_subsets)
    clearances = None if collisions is None else tuple(collisions.check(q) for q in Qa)
    return TrajectoryAudit(
        info=arm.info(),
        time=t,
        has_time=time is not None,
        Q=Qa,
        measures=ft,
        clearances=clearances,
        structure=structural_check(arm),
    )
