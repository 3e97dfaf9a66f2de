"""The README's circle for the IK integrations' tests: the Panda from its best pose.

``ftarm plan panda --path circle --size 0.05`` starts at the best pose of
``optimize_pose(panda, effort=1.0, seed=0)`` (below, so the tests need no search) and follows a
5 cm circle in the xy plane that starts at its tip, the orientation held, over 10 s.
"""

from __future__ import annotations

import numpy as np

#: ``optimize_pose(load_arm("panda"), effort=1.0, seed=0).q`` (worst case 0.0939).
BEST = np.array(
    [
        0.09481633546484411,
        -0.9737820402344377,
        1.1755666050035822,
        -2.6534708904459867,
        -2.1016615210974954,
        3.0196273693641946,
        0.6668073793057352,
    ]
)

#: Waypoints of the circle (one IK step each: 20 Hz over 10 s).
WAYPOINTS = 200

#: Costs of the tracking task (position per m, orientation per rad), the damping task and
#: the fault-tolerance task.
TRACK_COST = 10.0
DAMPING_COST = 0.1
FAULT_TOLERANCE_COST = 0.01


def circle(arm):
    """The circle: 5 cm radius, from the best pose's tip, its orientation held."""
    import pinocchio as pin

    from ftarm.failure.plan import circle_path

    R, p = arm.tip_pose(BEST)
    return circle_path(
        arm,
        p - np.array([0.05, 0.0, 0.0]),
        0.05,
        orientation=pin.rpy.matrixToRpy(R),
        waypoints=WAYPOINTS,
        duration=10.0,
    )
