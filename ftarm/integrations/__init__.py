"""Fault tolerance inside the differential-IK libraries people already use.

- :mod:`ftarm.integrations.pink`: a task and a barrier for pink (``pip install "ftarm[pink]"``),
  on a Pinocchio model;
- :mod:`ftarm.integrations.mink`: the same for mink (``pip install "ftarm[mink]"``), on a
  MuJoCo model;
- :mod:`ftarm.integrations.plan`: ``ftarm plan --ik pink``, the plan's motions by pink;
- :mod:`ftarm.integrations.measure`: the measure both use (a smooth lower bound of the worst
  case and its analytic gradient), on plain arrays;
- :mod:`ftarm.integrations.chain`: the arm inside a model, found by joint and tip names;
- :mod:`ftarm.integrations.circle`: the README's circle the integrations are measured on, and
  the worst case measured densely along a motion;
- :mod:`ftarm.integrations.extras`: the optional packages, with the extra that installs them.

Neither pink nor mink is imported here, nor by ``import ftarm``: each loads with its module.
"""

from __future__ import annotations

__all__: list[str] = []
