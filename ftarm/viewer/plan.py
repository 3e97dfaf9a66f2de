"""A planned motion in a scene: the arm along its tip path and, after a failure, its recovery.

:func:`animate_plan` plays a plan of :func:`ftarm.failure.plan.plan_motion` (read back with
:func:`ftarm.failure.plan.read_plan`): the arm follows the planned motion with the path drawn at the
tip. With a failure, the joint locks at the failure time (its link turns magenta there), the
other joints finish the path (:func:`ftarm.failure.plan.recover`), and a faint copy of the healthy
arm
goes on with the planned motion, as in :func:`ftarm.viewer.animate_circle`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.ik import tip_errors
from ftarm.failure.plan import PlanFile, recover
from ftarm.viewer._meshcat import Animation, mg
from ftarm.viewer.camera import _frame_camera
from ftarm.viewer.constants import GHOST_COLOR, LOCKED_COLOR, LOCKED_LINK_COLOR, TARGET_COLOR
from ftarm.viewer.drawing import _homogeneous, _key_pose, _overlay, _reset, _set_legend, _tube
from ftarm.viewer.joints import joint_index, reach
from ftarm.viewer.stage import _Stage

_FOREVER = 1e9  # [s] end time of a legend entry that lasts the whole animation
_REPEAT = 10_000  # animations loop this many times


@dataclass(frozen=True)
class PlanScene:
    """What :func:`animate_plan` shows.

    Attributes:
        robot: The arm's name.
        task: The plan's task.
        time: The waypoints' times [s].
        q: The motion of the solid arm ``(N, n)`` [rad or m]: the planned motion, or with a
            failure the planned one up to it and the recovery after.
        joint: The failed joint's name, or ``None``.
        at: The waypoint of the failure, or ``None``.
        locked_at: The failed joint's locked value [rad or m], or ``None``.
        error: Largest tip position error on the rest of the path [m] (0 without a failure).
        orientation_error: The same for the orientation [rad].
        recoverable: Within the plan's recovery tolerances.
        worst_case_min: The planned motion's smallest worst case.
    """

    robot: str
    task: str
    time: NDArray[np.float64] = field(repr=False)
    q: NDArray[np.float64] = field(repr=False)
    joint: str | None
    at: int | None
    locked_at: float | None
    error: float
    orientation_error: float
    recoverable: bool
    worst_case_min: float

    def legend(self) -> list[tuple[str, int | None]]:
        """The legend: ``(text, swatch colour or None)`` per line."""
        head = (
            f"{self.robot}: the planned motion along its path (task {self.task}), worst case "
            f"at least {self.worst_case_min:.4f}",
            None,
        )
        if self.joint is None:
            return [head, ("the tip path", TARGET_COLOR)]
        assert self.at is not None and self.locked_at is not None
        verdict = "recovers" if self.recoverable else "does not recover"
        return [
            head,
            (
                f"{self.joint} fails at t = {self.time[self.at]:g} s and locks at "
                f"{self.locked_at:.4f}; the other joints finish the path",
                LOCKED_LINK_COLOR,
            ),
            (
                f"arm with the failed joint: largest tip error {1000 * self.error:.3g} mm"
                + (
                    f", {np.degrees(self.orientation_error):.2f} deg"
                    if self.orientation_error
                    else ""
                )
                + f" on the rest of the path: it {verdict}",
                LOCKED_COLOR,
            ),
            ("healthy arm (faint): the planned motion", GHOST_COLOR),
            ("the tip path", TARGET_COLOR),
        ]

    def legend_text(self) -> list[str]:
        """The legend as plain lines."""
        return [text for text, _ in self.legend()]


def plan_failure(plan: PlanFile, joint: str | int | None, at_time: float | None) -> PlanScene:
    """The motion to show: the planned one, or with ``joint`` failing at the waypoint nearest
    ``at_time`` [s], its recovery (no meshcat; :func:`animate_plan` draws it)."""
    arm, path, Q = plan.arm, plan.path, plan.planned
    data = plan.data
    worst = float(data["planned"]["worst_case_min"])
    if joint is None:
        return PlanScene(
            arm.name, arm.task.name, path.time, Q, None, None, None, 0.0, 0.0, True, worst
        )
    f = joint_index(arm, joint)
    t = float(path.time[0] if at_time is None else at_time)
    k = int(np.argmin(np.abs(path.time - t)))
    k = min(k, len(path.time) - 2)
    motion = recover(arm, path, Q, [f], [k], bounds=plan.bounds)[0]
    _, ep, eo = tip_errors(arm, path.goals.take(np.arange(k + 1, len(Q))), motion[k + 1 :])
    tol = data["recovery_tolerance"]
    ok = ep.max() <= tol["position"] and (
        tol["orientation"] is None or eo.max() <= tol["orientation"]
    )
    return PlanScene(
        arm.name,
        arm.task.name,
        path.time,
        motion,
        arm.joint_names[f],
        k,
        float(Q[k, f]),
        float(ep.max()),
        float(eo.max()),
        bool(ok),
        worst,
    )


def animate_plan(viz: Any, plan: PlanFile, scene: PlanScene) -> PlanScene:
    """Animate ``scene`` (:func:`plan_failure`) of ``plan``: the arm, the path, the tip's
    trace and, with a failure, the locked link from the failure on and a faint healthy copy.

    Args:
        viz: The meshcat visualiser; its scene is replaced.
        plan: The plan read back.
        scene: What to show.

    Returns:
        ``scene``.
    """
    arm, healthy = plan.arm, plan.planned
    N = len(scene.time)
    _reset(viz)
    stage = _Stage(viz, arm)
    stage.display(scene.q[0])
    start = stage.placements(scene.q[0])
    tips = np.array([arm.tip_pose(q)[1] for q in scene.q])
    path_points = np.array([arm.tip_pose(q)[1] for q in healthy])  # the path, to the tip
    size = reach(arm, scene.q[0])
    tube = max(0.002 * size, 1e-3)
    viz["ftarm/target"].set_object(
        _tube(path_points, tube, closed=bool(np.allclose(path_points[0], path_points[-1]))),
        _overlay(TARGET_COLOR),
    )
    marker = 0.01 * size
    viz["ftarm/tip"].set_object(mg.Sphere(marker), _overlay(LOCKED_COLOR))
    viz["ftarm/tip"].set_transform(_homogeneous(np.eye(3), tips[0]))
    copies: dict[int, str] = {}
    ghosts: dict[int, str] = {}
    if scene.joint is not None:
        f = arm.joint_names.index(scene.joint)
        for i in stage.link_objects(f):
            path = f"ftarm/failure/{scene.joint}/link/{stage.objects[i].name}"
            if stage.solid(path, i, LOCKED_LINK_COLOR, 1.0):
                viz[path].set_transform(stage.solid_transform(i, start[i]))
                viz[path].set_property("visible", False)
                copies[i] = path
        for i in range(len(stage.objects)):
            path = f"ftarm/healthy/{stage.objects[i].name}"
            if stage.solid(path, i, GHOST_COLOR, 0.28):
                viz[path].set_transform(stage.solid_transform(i, start[i]))
                ghosts[i] = path
    duration = float(scene.time[-1] - scene.time[0])
    anim = Animation(default_framerate=(N - 1) / max(duration, 1e-9))
    for k in range(N):
        placed = stage.placements(scene.q[k])
        failed = scene.at is not None and k >= scene.at
        with anim.at_frame(viz, k) as frame:
            for i, node in enumerate(stage.nodes):
                _key_pose(frame[node], stage.pin_transform(i, placed[i]))
                if i in copies:
                    _key_pose(frame[copies[i]], stage.solid_transform(i, placed[i]))
                    frame[copies[i]].set_property("visible", "boolean", failed)
                    frame[node].set_property("visible", "boolean", not failed)
            _key_pose(frame["ftarm/tip"], _homogeneous(np.eye(3), tips[k]))
        if ghosts:
            placed = stage.placements(healthy[k])
            with anim.at_frame(viz, k) as frame:
                for i, path in ghosts.items():
                    _key_pose(frame[path], stage.solid_transform(i, placed[i]))
    _frame_camera(viz, np.vstack([stage.arm_points(scene.q[0]), path_points]))
    _set_legend(viz, [(0.0, _FOREVER, scene.legend())])
    viz.set_animation(anim, play=True, repetitions=_REPEAT)
    return scene
