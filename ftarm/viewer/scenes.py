"""The scenes: a locked joint, every joint's failure in turn, the circle with a joint frozen.

Each function takes a :class:`meshcat.Visualizer` first, replaces what it showed, and returns
the numbers it shows (:class:`~ftarm.viewer.failure.SceneInfo`,
:class:`~ftarm.viewer.motion.CircleInfo`); the package's docstring describes each scene.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ftarm.arm.arm import Arm
from ftarm.exceptions import InvalidInputError
from ftarm.viewer._meshcat import Animation, mg
from ftarm.viewer.camera import _frame_camera, _scene_points
from ftarm.viewer.constants import (
    GHOST_COLOR,
    HEALTHY_COLOR,
    LOCKED_COLOR,
    LOCKED_LINK_COLOR,
    TARGET_COLOR,
)
from ftarm.viewer.drawing import (
    _draw_ellipsoid,
    _draw_failure,
    _failure_color,
    _highlighted,
    _homogeneous,
    _key_pose,
    _overlay,
    _reset,
    _set_legend,
    _tube,
)
from ftarm.viewer.failure import SceneInfo, failure_summary
from ftarm.viewer.joints import reach
from ftarm.viewer.motion import CircleInfo, circle_axes, track_circle
from ftarm.viewer.stage import _Stage

#: Frames per second of the animations.
FPS = 30.0

_FOREVER = 1e9  # [s] end time of a legend entry that lasts the whole animation
_REPEAT = 10_000  # animations loop this many times


def show_locked_joint(
    viz: Any,
    arm: Arm,
    q: ArrayLike,
    joint: str | int,
    *,
    scale: float | None = None,
    label: str | None = None,
) -> SceneInfo:
    """Draw the arm at ``q`` with ``joint`` locked, and what is left of its dexterity.

    The scene: the arm from its URDF meshes, the locked joint's link in magenta
    (:data:`LOCKED_LINK_RGBA`); at the tip the healthy position ellipsoid (green, translucent)
    and the one left after the failure (outlined, in a colour far from the arm's own:
    :func:`~ftarm.viewer.colors.contrasting_color`), both at one scale; an arrow (blue) along the
    worst-case direction; and a legend (in pages written by :func:`export_html`).

    Args:
        viz: The meshcat visualiser; its scene is replaced.
        arm: The arm and its task space.
        q: Configuration [rad or m].
        joint: The locked joint (name or 0-based index, as ``critical_joint``).
        scale: Ellipsoid drawing scale [m per m/s] (default: see :func:`failure_summary`).
        label: How the pose was chosen, for the legend.

    Returns:
        The :class:`SceneInfo` with the numbers shown.

    Raises:
        JointNotFoundError: for an unknown joint.
    """
    info = failure_summary(arm, q, joint, scale=scale, label=label)
    _reset(viz)
    stage = _Stage(viz, arm)
    stage.display(info.q)
    placements = stage.placements(info.q)
    info = replace(info, locked_color=_failure_color(stage))
    _draw_ellipsoid(
        viz,
        "ftarm/healthy_ellipsoid",
        info.healthy_radii,
        info.healthy_axes,
        info.tip,
        info.scale,
        HEALTHY_COLOR,
        0.3,
    )
    _draw_failure(stage, info, placements)
    info = replace(info, highlighted=_highlighted(stage, info.index))
    for i in stage.link_objects(info.index):
        if stage.objects[i].name in info.highlighted:
            viz[stage.nodes[i]].set_property("visible", False)
    _frame_camera(viz, _scene_points(stage, info))
    _set_legend(viz, [(0.0, _FOREVER, info.legend())])
    return info


def animate_all_failures(
    viz: Any,
    arm: Arm,
    q: ArrayLike,
    *,
    seconds: float = 2.0,
    scale: float | None = None,
    label: str | None = None,
) -> tuple[SceneInfo, ...]:
    """An animation that steps through the failure of every joint in turn.

    Each joint is shown locked for ``seconds`` as in :func:`show_locked_joint` (its link in
    magenta, its ellipsoid and arrow, its legend); the healthy ellipsoid and the scale stay.

    Args:
        viz: The meshcat visualiser; its scene is replaced.
        arm: The arm and its task space.
        q: Configuration [rad or m].
        seconds: How long each failure is shown [s].
        scale: Ellipsoid drawing scale [m per m/s] (default: see :func:`failure_summary`).
        label: How the pose was chosen, for the legend.

    Returns:
        One :class:`SceneInfo` per joint, root to tip.
    """
    if not (math.isfinite(seconds) and seconds > 0):
        raise InvalidInputError(f"seconds per joint must be positive, got {seconds}")
    first = failure_summary(arm, q, arm.joint_names[0], scale=scale, label=label)
    infos = [first] + [
        failure_summary(arm, first.q, name, scale=first.scale, label=first.label)
        for name in arm.joint_names[1:]
    ]
    _reset(viz)
    stage = _Stage(viz, arm)
    stage.display(first.q)
    placements = stage.placements(first.q)
    _draw_ellipsoid(
        viz,
        "ftarm/healthy_ellipsoid",
        first.healthy_radii,
        first.healthy_axes,
        first.tip,
        first.scale,
        HEALTHY_COLOR,
        0.3,
    )
    color = _failure_color(stage)
    infos = [replace(info, locked_color=color) for info in infos]
    groups = []
    for k, info in enumerate(infos):
        groups.append(_draw_failure(stage, info, placements))
        infos[k] = replace(info, highlighted=_highlighted(stage, info.index))
    frames_per = max(1, round(seconds * FPS))
    anim = Animation(default_framerate=FPS)
    n = arm.n
    for f, (group, info) in enumerate(zip(groups, infos, strict=True)):
        originals = [
            stage.nodes[i]
            for i in stage.link_objects(f)
            if stage.objects[i].name in info.highlighted
        ]
        viz[group].set_property("visible", f == 0)
        for node in originals:
            viz[node].set_property("visible", f != 0)
        for k in range(n + 1):
            on = f == min(k, n - 1)
            with anim.at_frame(viz, k * frames_per) as frame:
                frame[group].set_property("visible", "boolean", on)
                for node in originals:
                    frame[node].set_property("visible", "boolean", not on)
    _frame_camera(viz, _scene_points(stage, first))
    period = frames_per / FPS
    _set_legend(
        viz,
        [
            (
                f * period,
                (f + 1) * period if f < n - 1 else _FOREVER,
                [
                    *info.legend(),
                    (f"animation: the failure of each joint in turn, {period:g} s each", None),
                ],
            )
            for f, info in enumerate(infos)
        ],
    )
    viz.set_animation(anim, play=True, repetitions=_REPEAT)
    return tuple(infos)


def animate_circle(
    viz: Any,
    arm: Arm,
    q: ArrayLike,
    joint: str | int,
    *,
    radius: float = 0.03,
    steps: int = 120,
    period: float = 4.0,
    label: str | None = None,
) -> CircleInfo:
    """An animation: the arm with ``joint`` frozen follows a small circle at the tip.

    The other joints move by resolved rate with the pseudo-inverse of ``fJ``
    (:func:`track_circle`); a faint copy of the healthy arm does the same with every joint.
    The circle starts at the tip and leaves along the worst-case direction. The legend gives
    both tracking errors.

    Args:
        viz: The meshcat visualiser; its scene is replaced.
        arm: The arm and its task space.
        q: Start configuration [rad or m].
        joint: The frozen joint (name or 0-based index).
        radius: Circle radius [m].
        steps: Animation frames over one turn.
        period: Duration of the turn [s].
        label: How the pose was chosen, for the legend.

    Returns:
        The :class:`CircleInfo`.
    """
    if steps < 2:
        raise InvalidInputError(f"the circle needs at least 2 steps, got {steps}")
    if not (math.isfinite(period) and period > 0):
        raise InvalidInputError(f"the period must be a positive number of seconds, got {period}")
    info = failure_summary(arm, q, joint, label=label)
    axes = circle_axes(info)
    kwargs: dict[str, Any] = {"radius": radius, "axes": axes, "frames": steps, "period": period}
    locked = track_circle(arm, info.q, info.index, **kwargs)
    healthy = track_circle(arm, info.q, None, **kwargs)
    _reset(viz)
    stage = _Stage(viz, arm)
    stage.display(info.q)
    start = stage.placements(info.q)
    link = [i for i in stage.link_objects(info.index)]
    info = replace(info, highlighted=_highlighted(stage, info.index))
    copies = {}
    for i in link:
        path = f"ftarm/failure/{info.joint}/link/{stage.objects[i].name}"
        if stage.solid(path, i, LOCKED_LINK_COLOR, 1.0):
            viz[path].set_transform(stage.solid_transform(i, start[i]))
            viz[stage.nodes[i]].set_property("visible", False)
            copies[i] = path
    ghosts = {}
    for i in range(len(stage.objects)):
        path = f"ftarm/healthy/{stage.objects[i].name}"
        if stage.solid(path, i, GHOST_COLOR, 0.28):
            viz[path].set_transform(stage.solid_transform(i, start[i]))
            ghosts[i] = path
    ring = np.array(
        [
            info.tip + radius * (1 - math.cos(a)) * axes[0] + radius * math.sin(a) * axes[1]
            for a in np.linspace(0, 2 * math.pi, 96, endpoint=False)
        ]
    )
    size = reach(arm, info.q)
    tube = max(0.06 * radius, 0.002 * size)
    # The circle, the failed arm's tip path and both tips are drawn over the arm (no depth
    # test), so that the hand never hides them.
    viz["ftarm/target"].set_object(_tube(ring, tube), _overlay(TARGET_COLOR))
    moved = np.linalg.norm(np.diff(locked.tip, axis=0), axis=1) > 1e-5
    trace = locked.tip[np.r_[0, np.flatnonzero(moved) + 1]]
    if len(trace) >= 2:
        viz["ftarm/trace_locked"].set_object(
            _tube(trace, 0.8 * tube, closed=False), _overlay(LOCKED_COLOR)
        )
    marker = max(0.2 * radius, 0.008 * size)
    viz["ftarm/tip_locked"].set_object(mg.Sphere(marker), _overlay(LOCKED_COLOR))
    viz["ftarm/tip_healthy"].set_object(mg.Sphere(0.8 * marker), _overlay(GHOST_COLOR))
    anim = Animation(default_framerate=steps / period)
    for k in range(steps + 1):
        placed = stage.placements(locked.q[k])
        with anim.at_frame(viz, k) as frame:
            for i, node in enumerate(stage.nodes):
                if i in copies:
                    _key_pose(frame[copies[i]], stage.solid_transform(i, placed[i]))
                else:
                    _key_pose(frame[node], stage.pin_transform(i, placed[i]))
            _key_pose(frame["ftarm/tip_locked"], _homogeneous(np.eye(3), locked.tip[k]))
        placed = stage.placements(healthy.q[k])
        with anim.at_frame(viz, k) as frame:
            for i, path in ghosts.items():
                _key_pose(frame[path], stage.solid_transform(i, placed[i]))
            _key_pose(frame["ftarm/tip_healthy"], _homogeneous(np.eye(3), healthy.tip[k]))
    viz["ftarm/tip_locked"].set_transform(_homogeneous(np.eye(3), info.tip))
    viz["ftarm/tip_healthy"].set_transform(_homogeneous(np.eye(3), info.tip))
    result = CircleInfo(
        scene=info, radius=radius, period=period, axes=axes, locked=locked, healthy=healthy
    )
    extent = np.vstack([stage.arm_points(info.q), ring])
    _frame_camera(viz, extent)
    _set_legend(viz, [(0.0, _FOREVER, result.legend())])
    viz.set_animation(anim, play=True, repetitions=_REPEAT)
    return result
