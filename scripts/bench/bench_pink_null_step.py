"""A candidate fix that did not hold: the fault-tolerance task as a normalised self-motion step.

Run: python scripts/bench/bench_pink_null_step.py [--speed 0.5] [--waypoints 100 200 201 400]

The task of :class:`ftarm.integrations.pink.FaultToleranceTask` asks pink to close part of
the gap to the ideal worst case; its step along the self-motion depends on the rate, on the
gradient's size and on the damping. This script tries the textbook alternative: a one-row task
along the unit self-motion direction that raises the smoothed worst case,
``n = N ds/dq / |N ds/dq|`` with ``N`` the null-space projector of the arm's task Jacobian, asking
for ``speed * dt`` [rad] along it each step (so its weight does not depend on the rate and,
``n`` being orthogonal to the tip task's rows, it does not fight the tracking to first order).
It follows the README's circle as ``scripts/bench/bench_pink_circle.py`` does (same start, same
steps, the same tip and damping tasks) and prints the same columns (the dense minimum: 10
poses per step between waypoints, :func:`ftarm.integrations.circle.dense_worst_case`).
Needs ``ftarm[pink]``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speed", type=float, default=0.5, help="self-motion speed [rad/s]")
    parser.add_argument("--waypoints", type=int, nargs="+", default=[100, 200, 201, 400])
    args = parser.parse_args(argv)

    import pinocchio as pin
    from pink import Configuration, solve_ik
    from pink.tasks import DampingTask, FrameTask, Task

    import ftarm
    from ftarm.arm.ik import tip_errors
    from ftarm.integrations import pink as integration
    from ftarm.integrations.circle import BEST_POSE as BEST
    from ftarm.integrations.circle import dense_worst_case, readme_circle

    arm = ftarm.load_arm("panda")

    class NullStep(Task):
        """``n . dq = speed * dt`` along the unit self-motion direction ``n``."""

        def __init__(self) -> None:
            super().__init__(cost=1.0)
            self.measure = integration.PinkMeasure(arm.tip)
            self.dt = 0.05

        def direction(self, conf: object) -> np.ndarray:
            cols = self.measure.columns(conf.model)
            J = self.measure.task.apply(
                self.measure.spatial(conf, cols)[:, cols.columns], cols.prismatic
            )
            g = self.measure(conf).gradient
            Ng = g - np.linalg.pinv(J) @ (J @ g)
            return cols.embed(Ng / max(float(np.linalg.norm(Ng)), 1e-12))

        def compute_jacobian(self, conf: object) -> np.ndarray:
            return -self.direction(conf)

        def compute_error(self, conf: object) -> np.ndarray:
            return np.array([args.speed * self.dt])

        def __repr__(self) -> str:
            return "NullStep"

    print("waypoints  min worst  dense min  mean worst  max error [mm]")
    for n in args.waypoints:
        path = readme_circle(arm, n)
        model = pin.Model(arm.kin.model)
        conf = Configuration(model, model.createData(), arm.to_pinocchio(BEST))
        cost = integration.TRACKING_COST
        track = FrameTask(arm.tip, position_cost=cost, orientation_cost=cost)
        step = NullStep()
        tasks = [track, DampingTask(cost=integration.DAMPING_COST), step]
        Q = np.empty((n, arm.n))
        Q[0] = BEST
        for k in range(1, n):
            span = float(path.time[k] - path.time[k - 1])
            steps = max(1, math.ceil(span / integration.STEP - 1e-9))
            step.dt = span / steps
            for i in range(1, steps + 1):
                goal = path.goals.values[k - 1] + (
                    path.goals.values[k] - path.goals.values[k - 1]
                ) * (i / steps)
                track.set_target(
                    pin.SE3(pin.rpy.rpyToMatrix(*goal[3:]), np.asarray(goal[:3], dtype=float))
                )
                conf.integrate_inplace(solve_ik(conf, tasks, step.dt, solver="daqp"), step.dt)
            Q[k] = arm.q_from_pinocchio(conf.q)
        _, error, _ = tip_errors(arm, path.goals, Q)
        worst = ftarm.fault_tolerance(arm.jacobians(Q, method="direct")).worst_case
        dense = dense_worst_case(arm, Q)
        print(
            f"{n:9d}  {float(worst.min()):9.5f}  {float(dense.min()):9.6f}  "
            f"{float(worst.mean()):10.4f}  {1000 * float(error.max()):14.3f}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
