r"""Objectives of the pose search: what the search maximises the minimum of, over failures.

Each objective gives, for every locked subset ``f``, a value :math:`g_f(q)`; the search
maximises :math:`\min_f g_f(q)`. An objective is one class with three methods:

- :meth:`Objective.values`: the per-subset values from the measures of a batch of poses (the
  global stage of the search ranks millions of poses with it);
- :meth:`Objective.values_and_gradients`: the values at one pose and their gradients with
  respect to the joints (the local stage);
- :meth:`Objective.confirm`: the values recomputed from scratch, with one SVD per subset (the
  search's result reports both).

A new objective (clearance-aware, two failures at once, ...) is a new class here, registered
in :data:`OBJECTIVE_TYPES`; the search has no ``if`` on objective names.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from ftarm.defaults import OBJECTIVES, ObjectiveName
from ftarm.exceptions import InvalidInputError
from ftarm.measures.gradients import (
    locked_sigma_gradients,
    relative_manipulability_gradients,
    sigma_max_gradient,
)
from ftarm.measures.locked import ZERO_RTOL, FaultTolerance, locked_svd

__all__ = [
    "OBJECTIVE_TYPES",
    "Index",
    "Objective",
    "ObjectiveName",
    "RelativeManipulability",
    "WorstCase",
    "get_objective",
]

Array = NDArray[np.float64]


class Objective(ABC):
    """The quantity whose minimum over locked subsets the pose search maximises."""

    #: The name the command line and the JSON use.
    name: ClassVar[str]

    #: Whether the objective is only defined for one failure at a time.
    single_failure_only: ClassVar[bool] = False

    @abstractmethod
    def values(self, ft: FaultTolerance) -> Array:
        """Per-subset values, shape ``(..., S)``, from measures of any batch shape (unitless)."""

    @abstractmethod
    def values_and_gradients(self, J: Array, dJ: Array, ft: FaultTolerance) -> tuple[Array, Array]:
        """Values ``(S,)`` at one pose and their gradients ``(S, n)`` [per rad or m].

        Args:
            J: Task Jacobian ``(m, n)``.
            dJ: Its derivatives ``(n, m, n)``, ``dJ[j] = dJ/dq_j``.
            ft: ``fault_tolerance(J, k)`` (unbatched).
        """

    @abstractmethod
    def confirm(self, J: Array, ft: FaultTolerance) -> Array:
        """The values ``(S,)`` at one pose recomputed from scratch (one SVD per subset)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def _svd_locked_values(J: Array, ft: FaultTolerance) -> Array:
    tol = np.array([ZERO_RTOL * np.linalg.norm(J, 2)])
    values, _ = locked_svd(J[None], ft.subsets, tol)
    return np.asarray(values[0])


class WorstCase(Objective):
    r""":math:`{}^f\sigma_m`: the dexterity left after the failure, in the task's units."""

    name = "worst-case"

    def values(self, ft: FaultTolerance) -> Array:
        return ft.locked_sigma_min

    def values_and_gradients(self, J: Array, dJ: Array, ft: FaultTolerance) -> tuple[Array, Array]:
        return ft.locked_sigma_min, locked_sigma_gradients(J, dJ, ft)

    def confirm(self, J: Array, ft: FaultTolerance) -> Array:
        return _svd_locked_values(J, ft)


class Index(Objective):
    r""":math:`{}^f\sigma_m / \sigma_1`: the same, scale-free (the index, per subset)."""

    name = "index"

    def values(self, ft: FaultTolerance) -> Array:
        s1 = ft.sigma[..., :1]
        return np.where(s1 > 0, ft.locked_sigma_min / np.where(s1 > 0, s1, 1.0), 0.0)

    def values_and_gradients(self, J: Array, dJ: Array, ft: FaultTolerance) -> tuple[Array, Array]:
        vals = ft.locked_sigma_min
        grad = locked_sigma_gradients(J, dJ, ft)
        s1 = float(ft.sigma[0])
        if s1 > 0:
            g1 = sigma_max_gradient(J, dJ)  # quotient rule on f_sigma_m / sigma_1
            grad = (grad * s1 - vals[:, None] * g1[None, :]) / s1**2
            vals = vals / s1
        return vals, grad

    def confirm(self, J: Array, ft: FaultTolerance) -> Array:
        values = _svd_locked_values(J, ft)
        s1 = np.linalg.norm(J, 2)
        return values / s1 if s1 > 0 else np.zeros_like(values)


class RelativeManipulability(Objective):
    r""":math:`\sqrt{N_f}`: the ratio of manipulability volumes after and before the failure
    (Roberts and Maciejewski); single failures only."""

    name = "relative-manipulability"
    single_failure_only = True

    def values(self, ft: FaultTolerance) -> Array:
        return ft.relative_manipulability

    def values_and_gradients(self, J: Array, dJ: Array, ft: FaultTolerance) -> tuple[Array, Array]:
        vals, grad = relative_manipulability_gradients(J, dJ)
        if ft.sigma[-1] <= 0:
            return np.zeros_like(vals), np.zeros_like(grad)
        return vals, grad

    def confirm(self, J: Array, ft: FaultTolerance) -> Array:
        """``prod(sigma(fJ)) / prod(sigma(J))`` from singular values (they keep the digits a
        ratio of determinants loses near singular poses)."""
        n = J.shape[1]
        s = np.linalg.svd(J, compute_uv=False)
        if s[-1] <= ZERO_RTOL * s[0]:
            return np.zeros(n)
        ratio = np.array(
            [
                float(np.prod(np.linalg.svd(np.delete(J, f, 1), compute_uv=False) / s))
                for f in range(n)
            ]
        )
        return np.where(ratio > ZERO_RTOL, ratio, 0.0)


#: The objectives by name (the command line's ``--objective`` choices).
OBJECTIVE_TYPES: dict[str, type[Objective]] = {
    cls.name: cls for cls in (WorstCase, Index, RelativeManipulability)
}
assert tuple(OBJECTIVE_TYPES) == OBJECTIVES, "ftarm.defaults.OBJECTIVES lists the same names"


def get_objective(objective: str | Objective, failures: int = 1) -> Objective:
    """An objective from its name (case and ``_``/``-`` do not matter) or as given.

    Raises:
        InvalidInputError: for an unknown name, or a single-failure objective with
            ``failures > 1``.
    """
    if isinstance(objective, Objective):
        chosen = objective
    else:
        key = str(objective).strip().lower().replace("_", "-")
        if key not in OBJECTIVE_TYPES:
            raise InvalidInputError(
                f"unknown objective {objective!r}; choose one of {', '.join(OBJECTIVE_TYPES)}"
            )
        chosen = OBJECTIVE_TYPES[key]()
    if chosen.single_failure_only and failures != 1:
        raise InvalidInputError(f"the {chosen.name} objective is for single failures")
    return chosen
