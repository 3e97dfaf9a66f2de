"""Quasi-random configurations: a scrambled Sobol sequence in the joint-limit box.

Workspace audits, the pose search and the atlas all draw their poses here, so a seed means
the same poses everywhere.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray


class SobolPoints:
    """A scrambled Sobol sequence in a box, drawn in chunks (the sequence continues).

    Args:
        dim: Dimension of the points (the number of arm joints).
        seed: Seed of the scrambling (``None``: fresh entropy).
    """

    def __init__(self, dim: int, seed: int | None) -> None:
        from scipy.stats import qmc

        self._sobol = qmc.Sobol(d=dim, scramble=True, seed=seed)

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
