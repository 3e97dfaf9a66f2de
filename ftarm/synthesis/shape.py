"""The body of a synthesised arm: capsules along its links, housings on its joints.

A chain (:mod:`ftarm.synthesis.dh`) says where the axes are; a real arm also needs bodies, and
bodies can
collide. The synthesised arms are drawn, and their collision geometry written, as cylinders:
along each straight piece of each link (the common normal to the next axis, then the offset
along it), a joint housing on each axis, and the tool link. Their radii follow the arm's
scale: the smaller of a fraction of L (in the pose tasks every axis passes at distance L from
the tool point, so the bodies must be thinner than that) and a fraction of the reach.

:func:`self_clearance` measures the pieces as capsules (a capsule contains its cylinder), so
a positive clearance means the cylinders of non-adjacent links do not touch. The synthesis
prefers arms that are clear at their nominal pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ftarm.synthesis.dh import ZERO_LENGTH, Chain

#: Link radius as fractions of L and of the reach (the smaller one counts).
LINK_RADIUS_OF_L = 0.1
LINK_RADIUS_OF_REACH = 0.015

#: Joint housing radius and length, as multiples of the link radius.
HOUSING_RADIUS = 2.0
HOUSING_LENGTH = 4.0


@dataclass(frozen=True)
class Piece:
    """One cylinder of the arm's body, in its link's frame.

    Attributes:
        link: 0 for the base, i for the link that joint i moves.
        start: One end [m], in the link's frame.
        end: The other end [m].
        radius: Its radius [m].
        kind: ``"housing"``, ``"link"`` or ``"base"``.
    """

    link: int
    start: NDArray[np.float64]
    end: NDArray[np.float64]
    radius: float
    kind: str

    @property
    def length(self) -> float:
        """Its length [m]."""
        return float(np.linalg.norm(self.end - self.start))


def link_radius(chain: Chain, length: float) -> float:
    """Radius [m] of the link cylinders of ``chain`` with characteristic length ``length``."""
    return min(LINK_RADIUS_OF_L * length, LINK_RADIUS_OF_REACH * chain.reach)


def pieces(chain: Chain, length: float) -> list[Piece]:
    """The cylinders of the arm's body (pieces shorter than the zero length are left out).

    Args:
        chain: The chain, in metres.
        length: Its characteristic length L [m].
    """
    r = link_radius(chain, length)
    half = 0.5 * HOUSING_LENGTH * r
    out = [
        Piece(0, np.array([0.0, 0.0, -half - 0.5 * r]), np.array([0.0, 0.0, -half]), 2 * r, "base")
    ]
    shortest = ZERO_LENGTH * chain.reach
    for i in range(chain.n):
        nxt = chain.placements[i + 1] if i + 1 < chain.n else chain.tool
        foot = np.array([nxt[0, 3], 0.0, 0.0])
        out.append(
            Piece(
                i + 1,
                np.array([0, 0, -half]),
                np.array([0, 0, half]),
                HOUSING_RADIUS * r,
                "housing",
            )
        )
        for a, b in ((np.zeros(3), foot), (foot, nxt[:3, 3].copy())):
            if np.linalg.norm(b - a) > shortest:
                out.append(Piece(i + 1, a, b, r, "link"))
    return out


def segment_distances(
    p0: NDArray[np.float64],
    p1: NDArray[np.float64],
    q0: NDArray[np.float64],
    q1: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Distances between the segments ``p0[k] p1[k]`` and ``q0[k] q1[k]``, arrays ``(K, 3)``
    (Ericson, *Real-Time Collision Detection*, 5.1.9, batched)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = np.einsum("ij,ij->i", d1, r)
    b = np.einsum("ij,ij->i", d1, d2)
    tiny = 1e-300
    a_ = np.where(a > tiny, a, 1.0)
    e_ = np.where(e > tiny, e, 1.0)
    denom = a * e - b * b
    s = np.where(
        denom > tiny, np.clip((b * f - c * e) / np.where(denom > tiny, denom, 1.0), 0, 1), 0.0
    )
    t = (b * s + f) / e_
    s = np.where(t < 0, np.clip(-c / a_, 0, 1), np.where(t > 1, np.clip((b - c) / a_, 0, 1), s))
    t = np.clip(t, 0, 1)
    # degenerate segments (points)
    s = np.where(a <= tiny, 0.0, s)
    t = np.where(a <= tiny, np.clip(f / e_, 0, 1), t)
    s = np.where((a > tiny) & (e <= tiny), np.clip(-c / a_, 0, 1), s)
    t = np.where(e <= tiny, 0.0, t)
    return np.linalg.norm((p0 + s[:, None] * d1) - (q0 + t[:, None] * d2), axis=1)


def self_clearance(
    chain: Chain, length: float, q: NDArray[np.float64] | None = None
) -> tuple[float, tuple[int, int]]:
    """Smallest gap [m] between the capsules of links that are not neighbours, at ``q``.

    Args:
        chain: The chain, in metres.
        length: Its characteristic length L [m].
        q: The configuration [rad] (default: the nominal pose, q = 0).

    Returns:
        ``(gap, (link a, link b))``: negative when two capsules overlap; ``inf`` and
        ``(-1, -1)`` for an arm too short to have such a pair.
    """
    frames = np.concatenate([np.eye(4)[None], chain.frames(q)])
    body = pieces(chain, length)
    link = np.array([p.link for p in body])
    radius = np.array([p.radius for p in body])
    R, t = frames[link, :3, :3], frames[link, :3, 3]
    start = np.einsum("kij,kj->ki", R, np.array([p.start for p in body])) + t
    end = np.einsum("kij,kj->ki", R, np.array([p.end for p in body])) + t
    i, j = np.triu_indices(len(body), 1)
    far = np.abs(link[i] - link[j]) >= 2
    i, j = i[far], j[far]
    if i.size == 0:
        return float("inf"), (-1, -1)
    gaps = segment_distances(start[i], end[i], start[j], end[j]) - radius[i] - radius[j]
    k = int(np.argmin(gaps))
    a, b = int(link[i[k]]), int(link[j[k]])
    return float(gaps[k]), (min(a, b), max(a, b))
