"""Compare an arm at a pose with the ideal fault-tolerant designs of the Givens algorithm.

The arm's Jacobian ``J = U Σ Vᵀ`` has a *normalised* form ``V_1ᵀ`` (its top m rows of ``Vᵀ``:
the same arm with every singular value set to 1). The Givens algorithm, started from the
arm's own ``Vᵀ``, rotates it into the nearest ideal design it finds: orthonormal rows and
every column of squared norm ``m/n``. Column by column, the angle and the norm ratio between
the arm's normalised column and its ideal counterpart tell a designer which joints carry too
much (ratio above 1: their failure costs most) or too little of the task.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm import Arm
from ftarm.exceptions import InvalidInputError
from ftarm.givens import GivensDesign, givens_design
from ftarm.measures import FaultTolerance, fault_tolerance


@dataclass(frozen=True)
class Comparison:
    """An arm at a pose against the ideal designs.

    Attributes:
        info: Identity keys of the arm.
        q: The pose [rad or m].
        measures: Fault-tolerance measures at ``q``.
        design: The Givens design started from the arm's own ``Vᵀ``.
        locked_ratio: ``locked_sigma_min / sigma_1`` for each joint (the ideal is
            ``measures.ideal`` for every joint).
        target_share: ``m / n``, the range share ``R_i`` of every joint in an ideal design.
        column_angle: Angle between each normalised column and its ideal counterpart [rad].
        norm_ratio: Norm of each normalised column over the ideal norm ``sqrt(m/n)``.
    """

    info: dict[str, Any]
    q: NDArray[np.float64]
    measures: FaultTolerance
    design: GivensDesign
    locked_ratio: NDArray[np.float64]
    target_share: float
    column_angle: NDArray[np.float64]
    norm_ratio: NDArray[np.float64]

    def to_dict(self) -> dict[str, Any]:
        """JSON form: identity keys, ``q``, the measures' keys and the comparison."""
        return {
            **self.info,
            "q": self.q.tolist(),
            **self.measures.to_dict(self.info["joint_names"]),
            "locked_ratio": self.locked_ratio.tolist(),
            "target_share": self.target_share,
            "column_angle": self.column_angle.tolist(),
            "norm_ratio": self.norm_ratio.tolist(),
            "design": {
                "vt": self.design.vt.tolist(),
                "jacobian": self.design.jacobian.tolist(),
                "sweeps": self.design.sweeps,
                "rotations": self.design.rotations,
                "worst_case": float(fault_tolerance(self.design.jacobian).worst_case),
            },
        }


def compare_with_ideal(arm: Arm, q: ArrayLike, *, within_limits: bool = True) -> Comparison:
    """Compare ``arm`` at ``q`` with the nearest ideal design (single failures).

    Args:
        arm: The arm and its task space (needs ``n > m``).
        q: The pose [rad or m].
        within_limits: Refuse a pose outside the joint limits.

    Returns:
        The :class:`Comparison`.
    """
    qv = arm.check_q(q, within_limits=within_limits)
    J = arm.jacobian(qv)
    m, n = J.shape
    if n <= m:
        raise InvalidInputError(
            f"{arm.name} has n = {n} joints for an m = {m} task: it is not redundant, so every "
            "failure leaves it singular and there is no ideal design to compare with; choose a "
            "smaller task (e.g. `task` position)",
            parameter="task",
        )
    ft = fault_tolerance(J)
    _, s, Vt = np.linalg.svd(J, full_matrices=True)
    design = givens_design(m, n, start=Vt)
    own = Vt[:m]
    ideal = design.jacobian
    dots = np.sum(own * ideal, axis=0)
    norms = np.linalg.norm(own, axis=0) * np.linalg.norm(ideal, axis=0)
    cos = np.where(norms > 0, dots / np.where(norms > 0, norms, 1.0), 0.0)
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    target = m / n
    s1 = float(s[0]) if s.size else 0.0
    return Comparison(
        info=arm.info(),
        q=qv,
        measures=ft,
        design=design,
        locked_ratio=ft.locked_sigma_min / s1 if s1 > 0 else np.zeros(n),
        target_share=target,
        column_angle=angle,
        norm_ratio=np.linalg.norm(own, axis=0) / np.sqrt(target),
    )
