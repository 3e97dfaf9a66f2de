r"""The velocity a task space can count on: the zonotope of joint velocity limits mapped by J.

With joint speeds bounded by :math:`|\dot q_i| \le v_i`, the task velocities the arm can make
form the zonotope :math:`Z = \{J\dot q\}`, the Minkowski sum of the segments
:math:`[-v_i j_i, v_i j_i]` (``j_i`` the columns of J). Its **inradius** is the speed
guaranteed in every direction. ``Z`` is centrally symmetric, so its largest ball is centred
at the origin and the inradius is the smallest support value over its facet normals:

.. math:: r = \min_{c} \sum_i |c^T g_i|, \qquad g_i = v_i j_i,

where ``c`` runs over the unit normals of the hyperplanes spanned by ``m - 1`` linearly
independent generators (every facet of a zonotope is such a hyperplane). A joint that locks
removes its generator, a joint slowed to ``alpha`` of its speed scales it by ``alpha``.

The maths works on plain arrays and knows nothing of robots: the units are those of J times
those of the limits (m/s for linear rows with J in m/rad and limits in rad/s).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.exceptions import InvalidInputError

__all__ = [
    "MAX_GENERATORS",
    "Zonotope",
    "locked_inradii",
    "slowed_inradii",
    "slowed_inradii_gradients",
    "velocity_zonotope",
    "zonotope_inradius",
]

#: Most joints (generators) :func:`velocity_zonotope` enumerates vertices for (``2**n`` sums).
MAX_GENERATORS = 16

#: Relative tolerance (to the largest generator) below which a direction counts as spanned.
_RANK_RTOL = 1e-12


@dataclass(frozen=True)
class Zonotope:
    r"""A velocity zonotope :math:`\{J\dot q : |\dot q_i| \le v_i\}` in half-space and vertex form.

    Attributes:
        generators: The segments' half-lengths :math:`g_i = v_i j_i`, shape ``(m, n)``.
        normals: Unit outward facet normals, shape ``(F, m)``; empty when the zonotope is not
            full-dimensional.
        offsets: Support values: the zonotope is ``{x : normals @ x <= offsets}``, shape
            ``(F,)`` [units of J times the limits].
        vertices: The vertices, shape ``(V, m)``, or shape ``(0, m)`` when it is flat.
        inradius: The radius of the largest ball centred at the origin inside it (0 when it
            is flat): the speed guaranteed in every direction.
    """

    generators: NDArray[np.float64]
    normals: NDArray[np.float64]
    offsets: NDArray[np.float64]
    vertices: NDArray[np.float64]
    inradius: float

    def contains(self, x: ArrayLike, *, rtol: float = 1e-9) -> bool:
        """Whether the point ``x`` ``(m,)`` lies in the zonotope, to ``rtol`` of its size."""
        if self.normals.shape[0] == 0:
            return False
        scale = float(np.abs(self.generators).sum()) or 1.0
        return bool(np.all(self.normals @ np.asarray(x, float) <= self.offsets + rtol * scale))


def _generators(jacobian: ArrayLike, limits: ArrayLike) -> NDArray[np.float64]:
    J = np.asarray(jacobian, dtype=float)
    if J.ndim != 2 or J.shape[0] < 1 or J.shape[1] < 1:
        raise InvalidInputError(f"the Jacobian must have shape (m, n), got {J.shape}")
    v = np.asarray(limits, dtype=float)
    if v.shape != (J.shape[1],):
        raise InvalidInputError(
            f"give one velocity limit per joint: {J.shape[1]} values, got shape {v.shape}"
        )
    if not (np.all(np.isfinite(J)) and np.all(np.isfinite(v))):
        raise InvalidInputError("the Jacobian and the velocity limits must be finite")
    if np.any(v < 0):
        raise InvalidInputError(f"velocity limits must be at least 0, got {v.tolist()}")
    return J * v


def _facets(G: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit facet normals (one of each +-pair) and their support values of ``sum |c.g_i|``."""
    m, n = G.shape
    scale = float(np.abs(G).max(initial=0.0))
    if scale == 0.0 or np.linalg.matrix_rank(G, tol=_RANK_RTOL * scale * max(m, n)) < m:
        return np.empty((0, m)), np.empty(0)
    if m == 1:
        return np.ones((1, 1)), np.array([float(np.abs(G).sum())])
    normals: list[NDArray[np.float64]] = []
    for subset in itertools.combinations(range(n), m - 1):
        _, s, vt = np.linalg.svd(G[:, subset].T)
        if s[-1] <= _RANK_RTOL * scale:
            continue  # the generators are dependent: no facet
        c = vt[-1]
        c = c * (1.0 if c[np.argmax(np.abs(c))] > 0 else -1.0)  # one of each +-pair
        if not any(abs(float(c @ d)) > 1 - 1e-12 for d in normals):
            normals.append(c)
    N = np.array(normals)
    return N, np.abs(N @ G).sum(axis=1)


def zonotope_inradius(jacobian: ArrayLike, limits: ArrayLike) -> float:
    r"""The speed guaranteed in every direction: the inradius of :math:`\{J\dot q\}`.

    Args:
        jacobian: The Jacobian, shape ``(m, n)``, finite.
        limits: The joint velocity limits :math:`v_i \ge 0`, shape ``(n,)``.

    Returns:
        The inradius [units of J times the limits]; 0 when the zonotope is flat (J times
        the limits has rank below ``m``).

    Raises:
        InvalidInputError: for badly shaped, non-finite or negative input.

    Example:
        >>> from ftarm.measures.capacity import zonotope_inradius
        >>> zonotope_inradius([[1.0, 0.0], [0.0, 2.0]], [1.0, 1.0])  # a 2 x 4 box
        1.0
    """
    G = _generators(jacobian, limits)
    _, offsets = _facets(G)
    return float(offsets.min()) if offsets.size else 0.0


def velocity_zonotope(jacobian: ArrayLike, limits: ArrayLike) -> Zonotope:
    r"""The velocity zonotope :math:`\{J\dot q : |\dot q_i| \le v_i\}`: facets, vertices, inradius.

    The facets come from the ``(m - 1)``-subsets of generators (exact); the vertices are the
    convex hull of the ``2**n`` signed sums of the generators.

    Args:
        jacobian: The Jacobian, shape ``(m, n)``, finite.
        limits: The joint velocity limits, shape ``(n,)``.

    Returns:
        The :class:`Zonotope`.

    Raises:
        InvalidInputError: for badly shaped, non-finite or negative input.
        InvalidInputError: also for more than :data:`MAX_GENERATORS` joints.
    """
    G = _generators(jacobian, limits)
    m, n = G.shape
    if n > MAX_GENERATORS:
        raise InvalidInputError(
            f"{n} joints give 2**{n} signed sums; the vertices are enumerated for at most "
            f"{MAX_GENERATORS} joints (zonotope_inradius has no such limit)"
        )
    half, offsets = _facets(G)
    if half.shape[0] == 0:
        return Zonotope(G, half, offsets, np.empty((0, m)), 0.0)
    normals = np.concatenate([half, -half])
    both = np.concatenate([offsets, offsets])
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=n)))
    points = signs @ G.T
    # A vertex is a signed sum on at least m facets (at least m tight hyperplanes).
    slack = both[None, :] - points @ normals.T
    tight = (slack <= 1e-9 * max(float(np.abs(G).sum()), math.ulp(1.0))).sum(axis=1)
    vertices = np.unique(np.round(points[tight >= m], 12), axis=0)
    return Zonotope(G, normals, both, vertices, float(offsets.min()))


def _pair_normals(G: NDArray[np.float64]) -> tuple[NDArray[np.float64], list[tuple[int, ...]]]:
    """Unnormalised normals of the hyperplanes spanned by ``r - 1`` generators, batched
    ``(..., P, r)`` for ``r <= 3`` rows, and the generator subsets ``P`` they come from."""
    r, n = G.shape[-2:]
    subsets: list[tuple[int, ...]]
    if r == 2:
        subsets = [(a,) for a in range(n)]
        normals = np.stack([-G[..., 1, :], G[..., 0, :]], axis=-1)  # (..., n, 2)
        return normals, subsets
    pairs = list(itertools.combinations(range(n), 2))
    subsets = list(pairs)
    a = np.array([p[0] for p in pairs])
    b = np.array([p[1] for p in pairs])
    Gt = np.swapaxes(G, -1, -2)  # (..., n, 3)
    return _cross(Gt[..., a, :], Gt[..., b, :]), subsets


def _cross(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cross products along the last axis (``np.cross`` without its axis handling, which
    costs more than the products on these small arrays)."""
    x0, x1, x2 = x[..., 0], x[..., 1], x[..., 2]
    y0, y1, y2 = y[..., 0], y[..., 1], y[..., 2]
    return np.stack([x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0], axis=-1)


def locked_inradii(jacobians: ArrayLike, limits: ArrayLike) -> NDArray[np.float64]:
    r"""The inradius of :math:`\{J\dot q\}` with each joint locked in turn, for a batch.

    Vectorised for task blocks of at most 3 rows (a linear or an angular block): the facet
    normals are cross products of generator pairs (perpendiculars for 2 rows), and locking
    joint ``f`` drops its generator from the support sums and the facets it spans.

    Args:
        jacobians: Shape ``(..., r, n)`` with ``1 <= r <= 3``, finite.
        limits: Joint velocity limits, shape ``(n,)``, at least 0.

    Returns:
        Shape ``(..., n)``: entry ``f`` is the inradius with joint ``f`` locked [units of J
        times the limits]; 0 where that zonotope is flat.
    """
    return slowed_inradii(jacobians, limits, 0.0)


def slowed_inradii(jacobians: ArrayLike, limits: ArrayLike, alpha: float) -> NDArray[np.float64]:
    r"""The inradius of :math:`\{J\dot q\}` with each joint slowed to ``alpha`` of its limit in
    turn, for a batch (``alpha = 0``: :func:`locked_inradii`).

    Slowing joint ``f`` scales its generator by ``alpha``: the facet normals keep their
    directions (those it spans scale by ``alpha``, and vanish at 0), and its share of every
    support sum :math:`\sum_i |c^T g_i|` scales by ``alpha``.

    Args:
        jacobians: Shape ``(..., r, n)`` with ``1 <= r <= 3``, finite.
        limits: Joint velocity limits, shape ``(n,)``, at least 0.
        alpha: The share of its limit the slowed joint keeps, in ``[0, 1]``.

    Returns:
        Shape ``(..., n)``: entry ``f`` is the inradius with joint ``f`` slowed [units of J
        times the limits]; 0 where that zonotope is flat.
    """
    J = np.asarray(jacobians, dtype=float)
    v = np.asarray(limits, dtype=float)
    _check_block(J, v, alpha)
    G = J * v
    if G.shape[-2] == 1:
        a = np.abs(G[..., 0, :])
        return a.sum(axis=-1)[..., None] - (1.0 - alpha) * a
    h, _ = _slowed_support(G, alpha)
    out = h.min(axis=-2)
    return np.where(np.isfinite(out), out, 0.0)


def _check_block(J: NDArray[np.float64], v: NDArray[np.float64], alpha: float) -> None:
    if J.ndim < 2 or not 1 <= J.shape[-2] <= 3 or v.shape != (J.shape[-1],):
        raise InvalidInputError(
            f"give Jacobians of shape (..., r, n) with 1 <= r <= 3 and n limits, got "
            f"{J.shape} and {v.shape}"
        )
    if not 0.0 <= alpha <= 1.0:
        raise InvalidInputError(f"the speed share alpha must be in [0, 1], got {alpha!r}")


def _slowed_support(
    G: NDArray[np.float64], alpha: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per facet hyperplane ``p`` and slowed joint ``f``, the support value of the unit normal,
    ``(..., P, n)`` (``inf`` where that hyperplane is no facet), and the unnormalised normals
    ``(..., P, r)``, for generators ``G (..., r, n)`` with ``2 <= r <= 3``."""
    n = G.shape[-1]
    normals, subsets = _pair_normals(G)
    size = np.linalg.norm(normals, axis=-1)  # (..., P)
    scale = np.abs(G).max(axis=(-2, -1))[..., None] ** (G.shape[-2] - 1)
    A = np.abs(np.einsum("...pr,...rn->...pn", normals, G))  # (..., P, n)
    support = A.sum(axis=-1, keepdims=True) - (1.0 - alpha) * A  # generator f scaled
    spans = np.zeros((len(subsets), n), dtype=bool)
    for p, subset in enumerate(subsets):
        spans[p, list(subset)] = True
    kept = np.where(spans, alpha, 1.0)  # a facet that f spans scales by alpha
    floor = _RANK_RTOL * np.maximum(scale, np.finfo(float).tiny)
    good = size[..., None] * kept > floor[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        h = np.where(good, support / np.where(size > 0, size, 1.0)[..., None], np.inf)
    return h, normals


def slowed_inradii_gradients(
    jacobian: ArrayLike, derivatives: ArrayLike, limits: ArrayLike, alpha: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r""":func:`slowed_inradii` at one pose and its derivatives along given directions of J.

    The inradius is the smallest support value :math:`h = \sum_i k_i |c^T g_i| / |c|` over
    the facet normals (``k_i = alpha`` for the slowed joint, 1 for the others); where the
    smallest is unique its derivative is the active facet's,

    .. math:: \dot h = \frac{\sum_i k_i\,\mathrm{sign}(c^T g_i)\,(\dot c^T g_i + c^T
        \dot g_i)}{|c|} - h\,\frac{c^T\dot c}{|c|^2},

    with :math:`c = g_a \times g_b` (3 rows; :math:`\dot c = \dot g_a \times g_b + g_a
    \times \dot g_b`) or :math:`c = (-g_{a,2}, g_{a,1})` (2 rows). At a tie of two facets
    it is one of the one-sided derivatives (the pose search treats the minimum over joints
    the same way).

    Args:
        jacobian: J, shape ``(r, n)`` with ``1 <= r <= 3``.
        derivatives: Directions ``dJ``, shape ``(k, r, n)`` (``dJ/dq_j`` for the gradient).
        limits: Joint velocity limits ``(n,)``.
        alpha: The slowed joint's share of its limit, in ``[0, 1]`` (0: locked).

    Returns:
        ``(values (n,), derivatives (n, k))`` [units of J times the limits, per unit of the
        direction]; the derivative is 0 where the value is 0 (a flat zonotope).
    """
    J = np.asarray(jacobian, dtype=float)
    dJ = np.asarray(derivatives, dtype=float)
    v = np.asarray(limits, dtype=float)
    if J.ndim != 2 or dJ.ndim != 3 or dJ.shape[1:] != J.shape:
        raise InvalidInputError(
            f"give J of shape (r, n) and directions of shape (k, r, n), got {J.shape} and "
            f"{dJ.shape}"
        )
    _check_block(J, v, alpha)
    G, dG = J * v, dJ * v
    r, n = G.shape
    weight = np.where(np.eye(n, dtype=bool), alpha, 1.0)  # (f, i)
    if r == 1:
        values = slowed_inradii(J, v, alpha)
        grad = weight @ (np.sign(G[0]) * dG[:, 0, :]).T
        return values, np.where(values[:, None] > 0, grad, 0.0)
    h, normals = _slowed_support(G, alpha)  # (P, n), (P, r)
    active = np.argmin(h, axis=0)  # (n,): the facet of each slowed joint
    least = h[active, np.arange(n)]
    values = np.where(np.isfinite(least), least, 0.0)
    c = normals[active]  # (f, r)
    if r == 2:  # c = (-g_a2, g_a1), the facet's generator a = the active index
        dc = np.stack([-dG[:, 1, active], dG[:, 0, active]], axis=-1)  # (k, f, 2)
    else:
        first, second = np.triu_indices(n, 1)  # the pairs in _pair_normals' order
        a, b = first[active], second[active]
        Gt, dGt = G.T, np.swapaxes(dG, -1, -2)
        dc = _cross(dGt[:, a], Gt[b]) + _cross(Gt[a], dGt[:, b])  # (k, f, 3)
    size = np.linalg.norm(c, axis=-1)  # (f,)
    signs = np.sign(c @ G) * weight  # (f, i)
    dsupport = ((dc @ G + c @ dG) * signs).sum(axis=-1).T  # (f, k)
    safe = np.where(size > 0, size, 1.0)[:, None]
    dsize = (dc @ c.T).diagonal(axis1=-2, axis2=-1).T / safe  # c . dc per f: (f, k)
    grad = (dsupport - values[:, None] * dsize) / safe
    return values, np.where(values[:, None] > 0, grad, 0.0)
