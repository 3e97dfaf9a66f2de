"""Quasi-random configurations: a scrambled Sobol sequence in the joint-limit box.

Workspace audits, the pose search and the atlas all draw their poses here, so a seed means
the same poses everywhere.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.checks import check_seed

__all__ = ["SobolPoints", "check_seed"]


class SobolPoints:
    """A scrambled Sobol sequence in a box, drawn in chunks (the sequence continues).

    ``start`` begins at point ``start`` of the sequence in O(bits) work, so each chunk of a
    sweep can draw its own points, bit for bit those of a draw from point 0.

    Args:
        dim: Dimension of the points (the number of arm joints).
        seed: Seed of the scrambling (``None``: fresh entropy).
        start: Index of the first point drawn.
    """

    def __init__(self, dim: int, seed: int | None, start: int = 0) -> None:
        from scipy.stats import qmc

        check_seed(seed)
        self._sobol = qmc.Sobol(d=dim, scramble=True, seed=seed)
        if start > 0:
            _jump(self._sobol, start)

    def draw(
        self, count: int, lower: NDArray[np.float64], upper: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The next ``count`` points, scaled to ``[lower, upper]``.

        Args:
            count: Number of points.
            lower: Lower corner of the box, shape ``(dim,)`` [rad or m].
            upper: Upper corner of the box, shape ``(dim,)`` [rad or m].

        Returns:
            Array of shape ``(count, dim)``.
        """
        with warnings.catch_warnings():
            # Balance is only exact for powers of two; partial chunks are fine for audits.
            warnings.simplefilter("ignore", UserWarning)
            u = self._sobol.random(count)
        return np.asarray(lower + u * (upper - lower), dtype=float)


def _jump(sobol: Any, start: int) -> None:
    """Move a fresh scipy ``Sobol`` engine to point ``start`` (``start >= 1``).

    scipy's ``fast_forward`` steps through every skipped point (O(start)). In Gray-code order
    the state after ``k`` points is the digital shift XOR the direction numbers of the set
    bits of ``gray(k - 1)``, which takes O(bits). Falls back to ``fast_forward`` if scipy's
    engine lacks the attributes this relies on (the tests compare both ways bit for bit).
    """
    shift, directions = getattr(sobol, "_shift", None), getattr(sobol, "_sv", None)
    if shift is None or directions is None or not hasattr(sobol, "_quasi"):  # pragma: no cover
        sobol.fast_forward(start)
        return
    gray = (start - 1) ^ ((start - 1) >> 1)
    quasi = shift.copy()
    bit = 0
    while gray:
        if gray & 1:
            quasi ^= directions[:, bit]
        gray >>= 1
        bit += 1
    sobol._quasi = quasi
    sobol.num_generated = start
