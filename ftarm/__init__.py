"""ftarm: how well a robot arm survives a joint failure, and where it should stand to survive best.

The public API. The maths (:func:`fault_tolerance`, :func:`givens_design`) works on plain
arrays; the arm layer turns a robot and a pose into Jacobians; sweeps run through an
executor (:func:`open_executor`: this process, or a Dask cluster). The meshcat viewer lives in
:mod:`ftarm.viewer` and is not imported here, so the maths loads without it.

Names are imported on first use (PEP 562), so ``import ftarm`` and ``ftarm --help`` do not
load Pinocchio or numba; the imports under ``TYPE_CHECKING`` below are the same names, for
type checkers and editors.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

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
    OutputError,
    OutputExistsError,
    OutsideLimitsError,
    PathNotFollowedError,
    RobotNotFoundError,
    TooManyCellsError,
    TooManySubsetsError,
)

if TYPE_CHECKING:
    from ftarm.arm import Arm, load_arm
    from ftarm.audit import (
        PoseAudit,
        TrajectoryAudit,
        WorkspaceAudit,
        audit_pose,
        audit_trajectory,
        audit_workspace,
    )
    from ftarm.cell import Cell, load_cell
    from ftarm.collision import Clearance
    from ftarm.compare import Comparison, compare_with_ideal
    from ftarm.constraints import UNCONSTRAINED, Constraints
    from ftarm.executor import DaskExecutor, EmbeddedExecutor, Executor, open_executor
    from ftarm.givens import GivensDesign, givens_design
    from ftarm.measures import FaultTolerance, fault_tolerance, ideal_worst_case
    from ftarm.optimize import PoseResult, optimize_pose
    from ftarm.plan import PlanResult, circle_path, line_path, plan_motion
    from ftarm.reach import ReachResult, reach_targets
    from ftarm.registry import robot_names
    from ftarm.synthesis import SynthesizedArm, synthesize
    from ftarm.tasks import TaskSpace, resolve_task
    from ftarm.two_failures import TwoFailureDesign, two_failure_design
    from ftarm.workmap import WorkMap, fault_tolerance_map

#: Where each lazily imported public name lives.
_LAZY = {
    "Arm": "ftarm.arm",
    "load_arm": "ftarm.arm",
    "PoseAudit": "ftarm.audit",
    "TrajectoryAudit": "ftarm.audit",
    "WorkspaceAudit": "ftarm.audit",
    "audit_pose": "ftarm.audit",
    "audit_trajectory": "ftarm.audit",
    "audit_workspace": "ftarm.audit",
    "Cell": "ftarm.cell",
    "load_cell": "ftarm.cell",
    "Clearance": "ftarm.collision",
    "Constraints": "ftarm.constraints",
    "UNCONSTRAINED": "ftarm.constraints",
    "Comparison": "ftarm.compare",
    "compare_with_ideal": "ftarm.compare",
    "DaskExecutor": "ftarm.executor",
    "EmbeddedExecutor": "ftarm.executor",
    "Executor": "ftarm.executor",
    "open_executor": "ftarm.executor",
    "GivensDesign": "ftarm.givens",
    "givens_design": "ftarm.givens",
    "FaultTolerance": "ftarm.measures",
    "fault_tolerance": "ftarm.measures",
    "ideal_worst_case": "ftarm.measures",
    "PoseResult": "ftarm.optimize",
    "optimize_pose": "ftarm.optimize",
    "robot_names": "ftarm.registry",
    "SynthesizedArm": "ftarm.synthesis",
    "synthesize": "ftarm.synthesis",
    "TwoFailureDesign": "ftarm.two_failures",
    "two_failure_design": "ftarm.two_failures",
    "TaskSpace": "ftarm.tasks",
    "resolve_task": "ftarm.tasks",
    "WorkMap": "ftarm.workmap",
    "fault_tolerance_map": "ftarm.workmap",
    "PlanResult": "ftarm.plan",
    "circle_path": "ftarm.plan",
    "line_path": "ftarm.plan",
    "plan_motion": "ftarm.plan",
    "ReachResult": "ftarm.reach",
    "reach_targets": "ftarm.reach",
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
    "FaultTolerance",
    "FrameNotFoundError",
    "FtarmError",
    "GivensDesign",
    "InvalidInputError",
    "JointNotFoundError",
    "LimitMarginError",
    "LockRangeError",
    "ModelError",
    "NoFeasiblePoseError",
    "NotOrthogonalError",
    "OutputError",
    "OutputExistsError",
    "OutsideLimitsError",
    "PathNotFollowedError",
    "PlanResult",
    "PoseAudit",
    "PoseResult",
    "ReachResult",
    "RobotNotFoundError",
    "SynthesizedArm",
    "TaskSpace",
    "TooManyCellsError",
    "TooManySubsetsError",
    "TrajectoryAudit",
    "TwoFailureDesign",
    "WorkMap",
    "WorkspaceAudit",
    "__version__",
    "audit_pose",
    "audit_trajectory",
    "audit_workspace",
    "circle_path",
    "compare_with_ideal",
    "fault_tolerance",
    "fault_tolerance_map",
    "givens_design",
    "ideal_worst_case",
    "line_path",
    "load_arm",
    "load_cell",
    "open_executor",
    "optimize_pose",
    "plan_motion",
    "reach_targets",
    "resolve_task",
    "robot_names",
    "synthesize",
    "two_failure_design",
]
