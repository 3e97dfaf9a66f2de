"""Compare an arm at a pose with the nearest ideal fault-tolerant design.

The arm's Jacobian ``J`` has a *normalised* form, its polar factor ``(J Jᵀ)^(-1/2) J``: the
same arm with every singular value set to 1, in its own task axes. The ideal designs for
``(m, n)`` have orthonormal rows and every column of squared norm ``m/n``. The comparison is
with the *nearest* one in the Frobenius norm (:mod:`ftarm.designs.nearest`; ``docs/theory.md``
defines it): the distance says how far the arm's architecture at that pose is from an optimal
fault-tolerant configuration, and column by column the angle and the norm ratio tell a designer
which joints carry too much (ratio above 1: their failure costs most) or too little of the
task. The paper's Givens sweeps started from the arm's own ``Vᵀ`` also give an ideal design,
kept as ``givens``; nothing makes it the nearest one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.arm.structure import Structure, structural_check
from ftarm.designs.givens import GivensDesign, givens_design
from ftarm.designs.nearest import NearestDesign, angles_or_none, column_angles, nearest_ideal_design
from ftarm.exceptions import InvalidInputError
from ftarm.measures.locked import FaultTolerance, fault_tolerance


@dataclass(frozen=True)
class Comparison:
    """An arm at a pose against the nearest ideal design.

    Matrices are in the arm's task axes (rows in ``task_rows`` order).

    Attributes:
        info: Identity keys of the arm.
        q: The pose [rad or m].
        measures: Fault-tolerance measures at ``q``.
        design: The nearest ideal design and how it was found.
        givens: The Givens design started from the arm's own ``Vᵀ`` (the paper's algorithm),
            in the SVD's coordinates: ``givens_jacobian`` is the same design in task axes.
        givens_jacobian: ``U @ givens.jacobian``, the Givens design in task axes.
        givens_distance: Its Frobenius distance to the arm's normalised Jacobian.
        givens_column_angle: Its per-joint column angles [rad] (NaN for zero columns).
        locked_ratio: ``locked_sigma_min / sigma_1`` for each joint (the ideal is
            ``measures.ideal`` for every joint).
        target_share: ``m / n``, the range share ``R_i`` of every joint in an ideal design.
        structure: The structural test of the arm in its task (:mod:`ftarm.arm.structure`).
    """

    info: dict[str, Any]
    q: NDArray[np.float64]
    measures: FaultTolerance
    design: NearestDesign
    givens: GivensDesign
    givens_jacobian: NDArray[np.float64]
    givens_distance: float
    givens_column_angle: NDArray[np.float64]
    locked_ratio: NDArray[np.float64]
    target_share: float
    structure: Structure

    @property
    def distance(self) -> float:
        """Frobenius distance from the arm's normalised Jacobian to the nearest ideal design."""
        return self.design.distance

    @property
    def column_angle(self) -> NDArray[np.float64]:
        """Angle between each normalised column and the nearest design's [rad]; NaN where the
        joint does not move the task."""
        return self.design.column_angle

    @property
    def norm_ratio(self) -> NDArray[np.float64]:
        """Norm of each normalised column over the ideal norm ``sqrt(m/n)``."""
        return self.design.norm_ratio

    @property
    def notes(self) -> list[str]:
        """Caveats in plain words (zero columns, rank deficiency)."""
        return self.design.notes(self.info["joint_names"])

    def to_dict(self) -> dict[str, Any]:
        """JSON form: identity keys, ``q``, the measures' keys and the comparison."""
        return {
            **self.info,
            "q": self.q.tolist(),
            **self.measures.to_dict(self.info["joint_names"]),
            **self.structure.to_dict(),
            "locked_ratio": self.locked_ratio.tolist(),
            "target_share": self.target_share,
            "normalised_jacobian": self.design.normalised.tolist(),
            "distance": self.distance,
            "column_angle": angles_or_none(self.column_angle),
            "norm_ratio": self.norm_ratio.tolist(),
            "notes": self.notes,
            "design": {
                **self.design.to_dict(),
                "worst_case": float(fault_tolerance(self.design.jacobian).worst_case),
            },
            "givens": {
                "vt": np.vstack((self.givens_jacobian, self.givens.vt[self.givens.m :])).tolist(),
                "jacobian": self.givens_jacobian.tolist(),
                "sweeps": self.givens.sweeps,
                "rotations": self.givens.rotations,
                "worst_case": float(fault_tolerance(self.givens.jacobian).worst_case),
                "distance": self.givens_distance,
                "column_angle": angles_or_none(self.givens_column_angle),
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

    Raises:
        InvalidInputError: for a pose outside the limits, a non-redundant arm, or a pose where
            the arm does not move the task at all.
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
    if float(ft.sigma[0]) == 0.0:
        raise InvalidInputError(
            f"{arm.name} does not move the {arm.task.name} task at this pose (J = 0); choose "
            "another pose"
        )
    design = nearest_ideal_design(J)
    U, _, Vt = np.linalg.svd(J, full_matrices=True)
    givens = givens_design(m, n, start=Vt)
    givens_jacobian = U @ givens.jacobian
    s1 = float(ft.sigma[0])
    return Comparison(
        info=arm.info(),
        q=qv,
        measures=ft,
        design=design,
        givens=givens,
        givens_jacobian=givens_jacobian,
        givens_distance=float(np.linalg.norm(design.normalised - givens_jacobian)),
        givens_column_angle=column_angles(design.normalised, givens_jacobian),
        locked_ratio=ft.locked_sigma_min / s1,
        target_share=m / n,
        structure=structural_check(arm, method="direct"),  # one pose: no kernels to load
    )
