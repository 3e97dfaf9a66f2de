"""The arm inside a Pinocchio model: its joints found by name, the tip frame, their columns."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.exceptions import (
    FrameNotFoundError,
    InvalidInputError,
    JointNotFoundError,
    ModelError,
    suggest,
)


@dataclass(frozen=True)
class ArmColumns:
    """Where the arm sits in a model's tangent space.

    Attributes:
        tip: The tip's name.
        tip_id: The tip's index in the model (a frame, a site or a body).
        joints: The arm's joint names, in chain order (root first).
        columns: Each arm joint's column in the model's tangent space ``(n,)``.
        prismatic: Which arm joints are prismatic ``(n,)``.
        nv: The model's tangent dimension.
    """

    tip: str
    tip_id: int
    joints: tuple[str, ...]
    columns: NDArray[np.intp]
    prismatic: NDArray[np.bool_]
    nv: int

    def embed(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """A row ``(1, nv)`` with ``values`` (one per arm joint) in the arm's columns."""
        row = np.zeros((1, self.nv))
        row[0, self.columns] = values
        return row


def positive(value: float, name: str) -> float:
    """``value`` as a float, checked positive and finite.

    Raises:
        InvalidInputError: otherwise, naming the parameter.
    """
    if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
        raise InvalidInputError(
            f"`{name}` must be a positive number, got {value!r}", parameter=name
        )
    return float(value)


def check_floor(value: float) -> float:
    """A barrier's floor: a worst case, finite and not negative.

    Raises:
        InvalidInputError: otherwise.
    """
    if not (isinstance(value, int | float) and np.isfinite(value) and value >= 0):
        raise InvalidInputError(
            f"`floor` must be a worst case >= 0, got {value!r}", parameter="floor"
        )
    return float(value)


def check_joint_names(joints: Sequence[str] | None) -> tuple[str, ...] | None:
    """The joint names a caller gave, as a tuple (``None`` stays ``None``).

    Raises:
        InvalidInputError: for a bare string, a non-string or a repeated name.
    """
    if joints is None:
        return None
    if isinstance(joints, str) or not all(isinstance(j, str) for j in joints):
        raise InvalidInputError(
            f"`joints` must be a sequence of joint names, got {joints!r}", parameter="joints"
        )
    names = tuple(joints)
    if len(set(names)) != len(names) or not names:
        raise InvalidInputError(
            f"`joints` must name each arm joint once, got {list(names)}", parameter="joints"
        )
    return names


def pick_joints(
    chain: Sequence[tuple[str, int]],
    joints: tuple[str, ...] | None,
    every: Sequence[str],
    tip: str,
    model_name: str,
) -> list[str]:
    """The arm's joints among the chain's ``(name, degrees of freedom)``, root first.

    Args:
        chain: The joints from the root to the tip, root first, with their DOF count.
        joints: The names the caller gave (``None``: every joint of the chain).
        every: Every joint name of the model (for the suggestions).
        tip: The tip's name, for the messages.
        model_name: The model's name, for the messages.

    Raises:
        JointNotFoundError: for a name not in the model, or not on the chain to the tip.
        ModelError: for a chain with a multi-DOF joint (a floating base) and no names, a
            named joint with more than one degree of freedom, or an empty chain.
    """
    dof = dict(chain)
    if joints is None:
        multi = [name for name, nv in chain if nv != 1]
        if multi:
            raise ModelError(
                f"the chain to {tip!r} in {model_name} has the joint {multi[0]!r} with "
                f"{dof[multi[0]]} degrees of freedom (a floating base?): name the arm's "
                "joints with joints=[...]",
                parameter="joints",
            )
        picked = [name for name, _ in chain]
    else:
        for name in joints:
            if name not in every:
                raise JointNotFoundError(
                    f"joint {name!r} is not in {model_name}; {suggest(name, every)}",
                    parameter="joints",
                )
            if name not in dof:
                raise JointNotFoundError(
                    f"joint {name!r} is not on the chain from the root to {tip!r}; "
                    f"{suggest(name, list(dof))}",
                    parameter="joints",
                )
            if dof[name] != 1:
                raise ModelError(
                    f"joint {name!r} has {dof[name]} degrees of freedom; an arm joint has one",
                    parameter="joints",
                )
        picked = [name for name, _ in chain if name in joints]
    if not picked:
        raise ModelError(f"no joint moves {tip!r} in {model_name}", parameter="tip")
    return picked


def pinocchio_columns(model: Any, tip: str, joints: tuple[str, ...] | None) -> ArmColumns:
    """The arm in a ``pin.Model``: ``tip`` a frame, ``joints`` (default: the chain to it).

    Raises:
        FrameNotFoundError: when the model has no frame ``tip`` (the message lists some).
        JointNotFoundError, ModelError: as :func:`pick_joints`.
    """
    label = model.name or "the model"
    if not isinstance(tip, str) or not model.existFrame(tip):
        frames = [f.name for f in model.frames]
        raise FrameNotFoundError(
            f"frame {tip!r} is not in {label}; {suggest(str(tip), frames)}", parameter="tip"
        )
    tip_id = int(model.getFrameId(tip))
    chain: list[tuple[str, int]] = []
    jid = int(model.frames[tip_id].parentJoint)
    while jid > 0:
        chain.append((str(model.names[jid]), int(model.joints[jid].nv)))
        jid = int(model.parents[jid])
    chain.reverse()
    picked = pick_joints(chain, joints, list(model.names)[1:], tip, label)
    ids = [int(model.getJointId(name)) for name in picked]
    kinds = [model.joints[i].shortname() for i in ids]
    return ArmColumns(
        tip=tip,
        tip_id=tip_id,
        joints=tuple(picked),
        columns=np.array([model.joints[i].idx_v for i in ids], dtype=np.intp),
        prismatic=np.array(["Prismatic" in k or k.startswith("JointModelP") for k in kinds]),
        nv=int(model.nv),
    )
