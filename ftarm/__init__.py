"""ftarm: how well a robot arm survives a joint failure, and where it should stand to survive best.

The public API. The maths (:func:`fault_tolerance`, :func:`givens_design`) works on plain
arrays; the arm layer turns a robot and a pose into Jacobians; sweeps run through an
executor (:func:`open_executor`: this process, or a Dask cluster). The meshcat viewer lives in
:mod:`ftarm.viewer` and is not imported here, so the maths loads without it.
"""

from ftarm.arm import Arm, load_arm
from ftarm.audit import (
    PoseAudit,
    TrajectoryAudit,
    WorkspaceAudit,
    audit_pose,
    audit_trajectory,
    audit_workspace,
)
from ftarm.compare import Comparison, compare_with_ideal
from ftarm.exceptions import (
    ChunkError,
    ConvergenceError,
    ExecutorError,
    FrameNotFoundError,
    FtarmError,
    InvalidInputError,
    JointNotFoundError,
    ModelError,
    NotOrthogonalError,
    OutputError,
    RobotNotFoundError,
    TooManySubsetsError,
)
from ftarm.executor import DaskExecutor, EmbeddedExecutor, Executor, open_executor
from ftarm.givens import GivensDesign, givens_design
from ftarm.measures import FaultTolerance, fault_tolerance, ideal_worst_case
from ftarm.optimize import PoseResult, optimize_pose
from ftarm.registry import robot_names
from ftarm.tasks import TaskSpace, resolve_task

__version__ = "0.1.0"

__all__ = [
    "Arm",
    "ChunkError",
    "Comparison",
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
    "ModelError",
    "NotOrthogonalError",
    "OutputError",
    "PoseAudit",
    "PoseResult",
    "RobotNotFoundError",
    "TaskSpace",
    "TooManySubsetsError",
    "TrajectoryAudit",
    "WorkspaceAudit",
    "__version__",
    "audit_pose",
    "audit_trajectory",
    "audit_workspace",
    "compare_with_ideal",
    "fault_tolerance",
    "givens_design",
    "ideal_worst_case",
    "load_arm",
    "open_executor",
    "optimize_pose",
    "resolve_task",
    "robot_names",
]
