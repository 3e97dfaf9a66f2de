"""ftarm: how well a robot arm survives a joint failure, and where it should stand to survive best.

The names below are the public API: the functions a user calls, their results, and the
exception bases. They are imported on first use (PEP 562, one table: ``_LAZY``), so
``import ftarm`` and ``ftarm --help`` load neither Pinocchio nor numba.

The packages, named after the questions they answer (docs/development.md has the layers):

- ``ftarm.measures``: what dexterity is left when joints lock, on plain arrays;
- ``ftarm.designs``: ideal fault-tolerant designs (Givens sweeps, two failures, the nearest
  design, the seed paper's examples);
- ``ftarm.description``: URDF, xacro and MJCF files read safely, their meshes and SRDFs;
- ``ftarm.arm``: the arm, a chain of joints with a task space (model, registry, IK, sampling);
- ``ftarm.cell``: the work cell, the collision model, and what a usable pose satisfies;
- ``ftarm.search``: the best nominal pose and its objectives;
- ``ftarm.audit``: audits at a pose, along a trajectory, over the workspace; comparisons;
- ``ftarm.workmap``: where to put the work, a map over the workspace;
- ``ftarm.failure``: what is left after the failure (reach, plans, the locked URDF, operating
  limits and the probability of finishing);
- ``ftarm.synthesis``: real arms built from ideal designs;
- ``ftarm.viewer``: meshcat scenes (not imported here, so the maths loads without it);
- ``ftarm.io``, ``ftarm.cli``: files in and out, and the command line;
- plumbing: ``ftarm.exceptions``, ``ftarm.defaults``, ``ftarm.checks``, ``ftarm.executor``
  (this process or a Dask cluster).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ftarm import _moved
from ftarm._version import __version__
from ftarm.exceptions import (
    CellError,
    ChunkError,
    CollisionModelError,
    ConvergenceError,
    ExecutorError,
    FrameNotFoundError,
    FtarmError,
    InvalidInputError,
    JointNotFoundError,
    LimitMarginError,
    LockRangeError,
    ModelError,
    NoFeasiblePoseError,
    NotOrthogonalError,
    OutOfMemoryError,
    OutputError,
    OutputExistsError,
    OutsideLimitsError,
    PackageNotFoundError,
    PathNotFollowedError,
    RobotNotFoundError,
    TooManyCellsError,
    TooManySubsetsError,
)

if TYPE_CHECKING:
    from ftarm.arm.arm import Arm, load_arm
    from ftarm.arm.registry import robot_names
    from ftarm.arm.structure import Structure, structural_check
    from ftarm.arm.tasks import TaskSpace, resolve_task
    from ftarm.audit.audit import (
        PoseAudit,
        TrajectoryAudit,
        WorkspaceAudit,
        audit_pose,
        audit_trajectory,
        audit_workspace,
    )
    from ftarm.audit.compare import Comparison, compare_with_ideal
    from ftarm.cell.collision import Clearance
    from ftarm.cell.constraints import UNCONSTRAINED, Constraints
    from ftarm.cell.obstacles import Cell, load_cell
    from ftarm.designs.givens import GivensDesign, givens_design
    from ftarm.designs.nearest import NearestDesign, nearest_ideal_design
    from ftarm.designs.two_failures import TwoFailureDesign, two_failure_design
    from ftarm.executor import DaskExecutor, EmbeddedExecutor, Executor, open_executor
    from ftarm.failure.completion import completion_probability
    from ftarm.failure.limits import LimitsDesign, design_limits
    from ftarm.failure.modes import FailureMode, FailureModeAudit, audit_failure_mode
    from ftarm.failure.plan import PlanResult, circle_path, line_path, plan_motion
    from ftarm.failure.reach import ReachResult, reach_targets
    from ftarm.failure.tolerant_workspace import PlanarChain, planar_chain
    from ftarm.measures.locked import FaultTolerance, fault_tolerance, ideal_worst_case
    from ftarm.search.optimize import PoseResult, optimize_pose
    from ftarm.synthesis.builder import SynthesizedArm, synthesize
    from ftarm.workmap import WorkMap, fault_tolerance_map

_moved.install()

#: Where each lazily imported public name lives.
_LAZY = {
    "Arm": "ftarm.arm.arm",
    "load_arm": "ftarm.arm.arm",
    "PoseAudit": "ftarm.audit.audit",
    "TrajectoryAudit": "ftarm.audit.audit",
    "WorkspaceAudit": "ftarm.audit.audit",
    "audit_pose": "ftarm.audit.audit",
    "audit_trajectory": "ftarm.audit.audit",
    "audit_workspace": "ftarm.audit.audit",
    "Cell": "ftarm.cell.obstacles",
    "load_cell": "ftarm.cell.obstacles",
    "Clearance": "ftarm.cell.collision",
    "Constraints": "ftarm.cell.constraints",
    "UNCONSTRAINED": "ftarm.cell.constraints",
    "Comparison": "ftarm.audit.compare",
    "compare_with_ideal": "ftarm.audit.compare",
    "DaskExecutor": "ftarm.executor",
    "EmbeddedExecutor": "ftarm.executor",
    "Executor": "ftarm.executor",
    "open_executor": "ftarm.executor",
    "GivensDesign": "ftarm.designs.givens",
    "givens_design": "ftarm.designs.givens",
    "FaultTolerance": "ftarm.measures.locked",
    "fault_tolerance": "ftarm.measures.locked",
    "ideal_worst_case": "ftarm.measures.locked",
    "NearestDesign": "ftarm.designs.nearest",
    "nearest_ideal_design": "ftarm.designs.nearest",
    "PoseResult": "ftarm.search.optimize",
    "optimize_pose": "ftarm.search.optimize",
    "robot_names": "ftarm.arm.registry",
    "Structure": "ftarm.arm.structure",
    "structural_check": "ftarm.arm.structure",
    "SynthesizedArm": "ftarm.synthesis.builder",
    "synthesize": "ftarm.synthesis.builder",
    "TwoFailureDesign": "ftarm.designs.two_failures",
    "two_failure_design": "ftarm.designs.two_failures",
    "TaskSpace": "ftarm.arm.tasks",
    "resolve_task": "ftarm.arm.tasks",
    "WorkMap": "ftarm.workmap",
    "fault_tolerance_map": "ftarm.workmap",
    "PlanResult": "ftarm.failure.plan",
    "circle_path": "ftarm.failure.plan",
    "line_path": "ftarm.failure.plan",
    "plan_motion": "ftarm.failure.plan",
    "ReachResult": "ftarm.failure.reach",
    "reach_targets": "ftarm.failure.reach",
    "completion_probability": "ftarm.failure.completion",
    "LimitsDesign": "ftarm.failure.limits",
    "design_limits": "ftarm.failure.limits",
    "FailureMode": "ftarm.failure.modes",
    "FailureModeAudit": "ftarm.failure.modes",
    "audit_failure_mode": "ftarm.failure.modes",
    "PlanarChain": "ftarm.failure.tolerant_workspace",
    "planar_chain": "ftarm.failure.tolerant_workspace",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'ftarm' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "UNCONSTRAINED",
    "Arm",
    "Cell",
    "CellError",
    "ChunkError",
    "Clearance",
    "CollisionModelError",
    "Comparison",
    "Constraints",
    "ConvergenceError",
    "DaskExecutor",
    "EmbeddedExecutor",
    "Executor",
    "ExecutorError",
    "FailureMode",
    "FailureModeAudit",
    "FaultTolerance",
    "FrameNotFoundError",
    "FtarmError",
    "GivensDesign",
    "InvalidInputError",
    "JointNotFoundError",
    "LimitMarginError",
    "LimitsDesign",
    "LockRangeError",
    "ModelError",
    "NearestDesign",
    "NoFeasiblePoseError",
    "NotOrthogonalError",
    "OutOfMemoryError",
    "OutputError",
    "OutputExistsError",
    "OutsideLimitsError",
    "PackageNotFoundError",
    "PathNotFollowedError",
    "PlanResult",
    "PlanarChain",
    "PoseAudit",
    "PoseResult",
    "ReachResult",
    "RobotNotFoundError",
    "Structure",
    "SynthesizedArm",
    "TaskSpace",
    "TooManyCellsError",
    "TooManySubsetsError",
    "TrajectoryAudit",
    "TwoFailureDesign",
    "WorkMap",
    "WorkspaceAudit",
    "__version__",
    "audit_failure_mode",
    "audit_pose",
    "audit_trajectory",
    "audit_workspace",
    "circle_path",
    "compare_with_ideal",
    "completion_probability",
    "design_limits",
    "fault_tolerance",
    "fault_tolerance_map",
    "givens_design",
    "ideal_worst_case",
    "line_path",
    "load_arm",
    "load_cell",
    "nearest_ideal_design",
    "open_executor",
    "optimize_pose",
    "plan_motion",
    "planar_chain",
    "reach_targets",
    "resolve_task",
    "robot_names",
    "structural_check",
    "synthesize",
    "two_failure_design",
]
