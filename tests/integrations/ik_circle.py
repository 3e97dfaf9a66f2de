"""The README's circle for the IK integrations' tests: the Panda from its best pose.

The circle and its start are :mod:`ftarm.integrations.circle`'s (one definition for the tests,
the benchmarks and notebook 06); here, the tests' pink and mink loops around them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ftarm.integrations.circle import BEST_POSE as BEST
from ftarm.integrations.circle import readme_circle

#: Waypoints of the circle (one IK step each: 20 Hz over 10 s).
WAYPOINTS = 200

#: The costs of :func:`ftarm.integrations.pink.follow_path`: the tip task (position per m,
#: orientation per rad), the damping task, the fault-tolerance task.
TRACK_COST = 10.0
DAMPING_COST = 0.1
FAULT_TOLERANCE_COST = 0.01


def circle(arm, waypoints=WAYPOINTS):
    """The README's circle (:func:`ftarm.integrations.circle.readme_circle`)."""
    return readme_circle(arm, waypoints)


class Followed(NamedTuple):
    """One motion along the path: the worst case and the tip position error [m] at each
    waypoint after the start, and the arm's joints at every waypoint, the start included."""

    worst: np.ndarray
    error: np.ndarray
    Q: np.ndarray


def steps(path):
    """Each waypoint's goal and the pink steps to it, as follow_path takes them: steps of at
    most STEP seconds towards goals interpolated between waypoints; yields
    ``(waypoint goal, [(step goal, dt), ...])``."""
    import math

    from ftarm.integrations.pink import STEP

    values = path.goals.values
    for k in range(1, len(path.time)):
        span = float(path.time[k] - path.time[k - 1])
        count = max(1, math.ceil(span / STEP - 1e-9))
        sub = [
            (values[k - 1] + (values[k] - values[k - 1]) * (i / count), span / count)
            for i in range(1, count + 1)
        ]
        yield values[k], sub


def follow_pink(model, arm, path, extra, barriers=()):
    """Follow the path with pink in follow_path's steps (:func:`steps`), tracking the tip pose
    with a damping task, ``extra`` tasks and ``barriers``; returns the :class:`Followed`
    motion."""
    import pink
    import pinocchio as pin

    import ftarm

    q = np.concatenate([BEST, [0.0, 0.0]])
    conf = pink.Configuration(model, model.createData(), q)
    track = pink.FrameTask("panda_hand_tcp", position_cost=TRACK_COST, orientation_cost=TRACK_COST)
    tasks = [track, pink.tasks.DampingTask(cost=DAMPING_COST), *extra]
    worst, error, Q = [], [], [BEST]
    for goal, sub in steps(path):
        for target, dt in sub:
            track.set_target(pin.SE3(pin.rpy.rpyToMatrix(*target[3:]), target[:3]))
            v = pink.solve_ik(conf, tasks, dt, solver="daqp", barriers=list(barriers))
            conf.integrate_inplace(v, dt)
        _, p = arm.tip_pose(conf.q[:7])
        error.append(float(np.linalg.norm(p - goal[:3])))
        worst.append(float(ftarm.fault_tolerance(arm.jacobian(conf.q[:7])).worst_case))
        Q.append(np.array(conf.q[:7]))
    return Followed(np.array(worst), np.array(error), np.array(Q))


def follow_mink(model, velocities, arm, path, extra, barriers=()):
    """The same with mink on a MuJoCo model: its configuration and velocity limits (pink's
    defaults) and ``barriers`` (mink limits), the same tasks and costs."""
    import mink
    import pinocchio as pin

    import ftarm

    conf = mink.Configuration(model, np.concatenate([BEST, [0.0, 0.0]]))
    track = mink.FrameTask(
        "panda_hand_tcp", "body", position_cost=TRACK_COST, orientation_cost=TRACK_COST
    )
    tasks = [track, mink.DampingTask(model, cost=DAMPING_COST), *extra]
    limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, velocities), *barriers]
    worst, error, Q = [], [], [BEST]
    for goal, sub in steps(path):
        for target, dt in sub:
            rotation = mink.SO3.from_matrix(pin.rpy.rpyToMatrix(*target[3:]))
            track.set_target(mink.SE3.from_rotation_and_translation(rotation, target[:3]))
            v = mink.solve_ik(conf, tasks, dt, solver="daqp", limits=limits)
            conf.integrate_inplace(v, dt)
        _, p = arm.tip_pose(conf.q[:7])
        error.append(float(np.linalg.norm(p - goal[:3])))
        worst.append(float(ftarm.fault_tolerance(arm.jacobian(conf.q[:7])).worst_case))
        Q.append(np.array(conf.q[:7]))
    return Followed(np.array(worst), np.array(error), np.array(Q))
