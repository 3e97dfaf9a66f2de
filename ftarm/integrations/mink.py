r"""Fault tolerance as a mink task and a mink limit (``pip install "ftarm[mink]"``).

The same measure as :mod:`ftarm.integrations.pink` (the smoothed worst case :math:`s(q)` of
:mod:`ftarm.integrations.measure`) on a MuJoCo model: :class:`FaultToleranceTask` raises it,
:class:`FaultToleranceBarrier` (a mink ``Limit``, given with ``limits=[...]``) keeps the worst
case above a floor (one row per locked joint, as pink's). The arm's joints are found by name
(default: every joint on the chain from the world to the tip), the tip is a site or a body,
the other joints are left alone. MuJoCo's
Jacobians (``mj_jacSite``, ``mj_jacBody``: world axes at the tip point) are Pinocchio's
``LOCAL_WORLD_ALIGNED`` ones, so both integrations give the same numbers at the same pose.

:func:`mujoco_model_from_urdf` loads a URDF in MuJoCo with its fixed links kept as bodies (so
a tool frame such as the Panda's ``panda_hand_tcp`` is a body to name).

The task's error is the whole gap to the ideal worst case (about 0.5 on a 7-joint arm), so the
QP must price joint speed, or each step leaps along the self-motion: give mink a
``DampingTask`` or a ``VelocityLimit`` beside it (pink's ``Configuration`` bounds the speed
from the URDF's velocity limits). On rtb-data's iiwa, holding the tip with the task at cost 0.1
and only a ``ConfigurationLimit``, one 10 ms step moved a joint 5.8 rad and the tip drifted
612 mm; with a ``DampingTask`` of cost 0.1 the worst case rose from 0.131 to 0.200 and the tip
stayed within 0.01 mm.

Example (``tests/integrations/test_mink.py`` runs it; the module needs the extra, so it is
not a doctest)::

    import numpy as np, mink
    from ftarm.arm.registry import get_spec
    from ftarm.integrations.mink import FaultToleranceTask, mujoco_model_from_urdf
    model = mujoco_model_from_urdf(get_spec("panda").urdf)
    q = np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.8, 0.5, 0.0, 0.0])
    configuration = mink.Configuration(model, q)
    hold = mink.FrameTask("panda_hand_tcp", "body", position_cost=1.0, orientation_cost=1.0)
    hold.set_target_from_configuration(configuration)
    ft = FaultToleranceTask("panda_hand_tcp", cost=0.01)
    damping = mink.DampingTask(model, cost=0.1)  # prices joint speed (see above)
    before = ft.measure(configuration).worst_case
    for _ in range(100):
        v = mink.solve_ik(configuration, [hold, ft, damping], 0.01, solver="daqp")
        configuration.integrate_inplace(v, 0.01)
    assert ft.measure(configuration).worst_case > before
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.exceptions import FrameNotFoundError, ModelError, suggest
from ftarm.integrations.chain import ArmColumns, check_floor, pick_joints, positive
from ftarm.integrations.extras import require
from ftarm.integrations.measure import ArmMeasure, BarrierTerms, TaskTerms

require("mink", "mink")
import mujoco  # noqa: E402  (mink brings it)
from mink.limits import Constraint, Limit  # noqa: E402
from mink.tasks import Task  # noqa: E402

__all__ = ["FaultToleranceBarrier", "FaultToleranceTask", "MinkMeasure", "mujoco_model_from_urdf"]

#: Degrees of freedom of MuJoCo's joint types.
_DOF = {
    int(mujoco.mjtJoint.mjJNT_FREE): 6,
    int(mujoco.mjtJoint.mjJNT_BALL): 3,
    int(mujoco.mjtJoint.mjJNT_SLIDE): 1,
    int(mujoco.mjtJoint.mjJNT_HINGE): 1,
}


def mujoco_model_from_urdf(
    path: str | Path,
    *,
    xacro_args: Mapping[str, str] | None = None,
    packages: Mapping[str, str | Path] | None = None,
    package_dirs: Sequence[str | Path] = (),
) -> Any:
    """A MuJoCo model of a URDF's kinematics: fixed links kept as bodies, no meshes.

    The file is read as ftarm reads it (a ``.xacro`` or ``.urdf.xacro`` file expanded by
    ftarm's xacro, which runs no code). The URDF's ``<visual>`` and ``<collision>`` elements
    are dropped (MuJoCo reads neither ``package://`` paths nor COLLADA meshes), MuJoCo is told
    not to merge links joined by fixed joints, so every link of the URDF is a body of the same
    name, and a link without ``<inertial>`` gets MuJoCo's bounds of 1 mg and 1e-9 kg m^2
    (``boundmass``, ``boundinertia``): MuJoCo refuses a moving body without mass, and mink
    uses only the kinematics.

    Args:
        path: The URDF or xacro file.
        xacro_args: Arguments of a xacro file (its ``<xacro:arg>``).
        packages: ``NAME -> folder`` of ROS packages for ``$(find NAME)``.
        package_dirs: Folders holding ROS packages.

    Returns:
        The ``mujoco.MjModel``.

    Raises:
        ModelError: for a missing file, an MJCF file (load it with
            ``mujoco.MjModel.from_xml_path``), or a file MuJoCo cannot read.
    """
    from ftarm.description.packages import PackageSearch
    from ftarm.description.sources import read_description

    search = PackageSearch.of(packages, package_dirs)
    description = read_description(path, xacro_args=xacro_args, packages=search)
    if description.xml is None:
        raise ModelError(
            f"{path} is an MJCF file: load it with mujoco.MjModel.from_xml_path",
            parameter="path",
        )
    text = re.sub(r"<(visual|collision)\b.*?</\1>", "", description.xml, flags=re.S)
    compiler = (
        '<mujoco><compiler fusestatic="false" discardvisual="true" boundmass="1e-6" '
        'boundinertia="1e-9"/></mujoco>'
    )
    text = re.sub(r"(<robot\b[^>]*>)", lambda m: m.group(1) + compiler, text, count=1)
    try:
        return mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ModelError(f"MuJoCo cannot read {path}: {first}") from None


def _names(model: Any, kind: Any, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, kind, i) or "" for i in range(count)]


def _find_tip(model: Any, tip: str) -> tuple[str, int, int]:
    """``(kind, id, body)`` of the tip: a site, else a body."""
    if isinstance(tip, str):
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, tip)
        if site >= 0:
            return "site", site, int(model.site_bodyid[site])
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tip)
        if body >= 0:
            return "body", body, body
    choices = _names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)
    choices += _names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody)
    raise FrameNotFoundError(
        f"no site or body {tip!r} in the MuJoCo model; {suggest(str(tip), choices)}",
        parameter="tip",
    )


def mujoco_columns(model: Any, tip: str, joints: tuple[str, ...] | None) -> tuple[str, ArmColumns]:
    """The arm in a ``mujoco.MjModel``: ``(tip kind, columns)``.

    Raises:
        FrameNotFoundError: when the model has no site or body ``tip``.
        JointNotFoundError, ModelError: as :func:`~ftarm.integrations.chain.pick_joints`.
    """
    kind, tip_id, body = _find_tip(model, tip)
    chain: list[tuple[str, int]] = []
    ids: dict[str, int] = {}
    while body > 0:
        start, count = int(model.body_jntadr[body]), int(model.body_jntnum[body])
        for jid in reversed(range(start, start + count)):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, jid) or f"joint {jid}"
            chain.append((name, _DOF[int(model.jnt_type[jid])]))
            ids[name] = jid
        body = int(model.body_parentid[body])
    chain.reverse()
    every = _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)
    picked = pick_joints(chain, joints, every, tip, "the MuJoCo model")
    jids = [ids[name] for name in picked]
    slide = int(mujoco.mjtJoint.mjJNT_SLIDE)
    columns = ArmColumns(
        tip=tip,
        tip_id=tip_id,
        joints=tuple(picked),
        columns=np.array([model.jnt_dofadr[j] for j in jids], dtype=np.intp),
        prismatic=np.array([int(model.jnt_type[j]) == slide for j in jids]),
        nv=int(model.nv),
    )
    return kind, columns


class MinkMeasure(ArmMeasure):
    """The smoothed worst case of the arm in a mink configuration's MuJoCo model.

    Constructed as :class:`~ftarm.integrations.measure.ArmMeasure` (the same arguments,
    checked there).
    """

    #: What the tip is in the model last found: ``"site"`` or ``"body"``.
    _kind = "body"

    def find(self, model: Any) -> ArmColumns:
        """The arm in a ``mujoco.MjModel`` (:func:`mujoco_columns`); the tip's kind kept."""
        self._kind, arm = mujoco_columns(model, self.tip, self.joints)
        return arm

    def key(self, configuration: Any) -> NDArray[np.float64]:
        """``configuration.data.qpos``."""
        return np.asarray(configuration.data.qpos)

    def spatial(self, configuration: Any, arm: ArmColumns) -> NDArray[np.float64]:
        """MuJoCo's ``mj_jacSite`` or ``mj_jacBody`` of the tip (world axes, tip point)."""
        model, data = configuration.model, configuration.data
        jac = np.zeros((6, model.nv))
        function = mujoco.mj_jacSite if self._kind == "site" else mujoco.mj_jacBody
        function(model, data, jac[:3], jac[3:], arm.tip_id)
        return jac


class FaultToleranceTask(TaskTerms, Task):
    r"""A mink task that raises the smoothed worst case :math:`s(q)` of the arm.

    As :class:`ftarm.integrations.pink.FaultToleranceTask`: error :math:`e = w^* - s(q)`
    (:math:`w^*` the ideal worst case of the arm's size), Jacobian
    :math:`-\partial s/\partial q`. Solve it beside a ``mink.DampingTask`` or a
    ``mink.VelocityLimit``: the error is the whole gap to :math:`w^*` (see the module).

    Args:
        tip: The tip site's or body's name.
        joints: The arm's joint names (default: the chain from the world to the tip).
        task: ftarm's task space of the measure.
        length: The task's characteristic length ``L`` [m].
        cost: The task's weight [cost] per unit of worst case (unitless).

    Raises:
        InvalidInputError: for a bad task, length, joint list or cost.
    """

    def __init__(
        self,
        tip: str,
        *,
        joints: Sequence[str] | None = None,
        task: str = "pose",
        length: float = 0.5,
        cost: float = 1.0,
    ) -> None:
        super().__init__(cost=np.array([positive(cost, "cost")]))
        self.measure = MinkMeasure(tip, joints=joints, task=task, length=length)

    def __repr__(self) -> str:
        m = self.measure
        return (
            f"FaultToleranceTask(tip={m.tip!r}, joints={m.joints}, task={m.task.name!r}, "
            f"length={m.task.length}, cost={float(self.cost[0])})"
        )


class FaultToleranceBarrier(BarrierTerms, Limit):
    r"""A mink limit that keeps the worst case above a floor (a barrier).

    One row per arm joint f, :math:`h_f(q) = {}^f\sigma_m(q) - w_0`
    (:class:`~ftarm.integrations.measure.BarrierTerms`); the step :math:`\Delta q` keeps
    :math:`\partial h_f/\partial q\,\Delta q \ge -\gamma\,\Delta t\,h_f` (pink's barrier
    condition), written as mink's :math:`G \Delta q \le h`. Give it with the model's own
    limits: ``limits=[mink.ConfigurationLimit(model), barrier]``.

    Args:
        tip: The tip site's or body's name.
        floor: The worst case to stay above (unitless, the task's units).
        joints: The arm's joint names (default: the chain from the world to the tip).
        task: ftarm's task space of the measure.
        length: The task's characteristic length ``L`` [m].
        gain: :math:`\gamma` [1/s].

    Raises:
        InvalidInputError: for a bad floor, task, length, joint list or gain.
    """

    def __init__(
        self,
        tip: str,
        floor: float,
        *,
        joints: Sequence[str] | None = None,
        task: str = "pose",
        length: float = 0.5,
        gain: float = 1.0,
    ) -> None:
        self.floor = check_floor(floor)
        self.gain = positive(gain, "gain")
        self.measure = MinkMeasure(tip, joints=joints, task=task, length=length)

    def compute_qp_inequalities(self, configuration: Any, dt: float) -> Any:
        """``Constraint(G, h)`` with :math:`G = -\\partial h_f/\\partial q`,
        :math:`h = \\gamma\\,\\Delta t\\,h_f` (one row per arm joint).

        Raises:
            InvalidInputError: at the first solve, from a configuration below the floor
                (:meth:`~ftarm.integrations.measure.BarrierTerms.check_start`).
        """
        self.check_start(configuration)
        G = -self.compute_jacobian(configuration)
        h = self.gain * dt * self.compute_barrier(configuration)
        return Constraint(G=G, h=h)

    def __repr__(self) -> str:
        m = self.measure
        return (
            f"FaultToleranceBarrier(tip={m.tip!r}, floor={self.floor}, joints={m.joints}, "
            f"task={m.task.name!r}, length={m.task.length}, gain={self.gain})"
        )
