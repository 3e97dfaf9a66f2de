"""The figure of a designed box: the healthy and failure-tolerant squares, and the ranges."""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.failure.limits import LimitsDesign
from ftarm.io.figures import finish_figure, new_figure


def limits_figure(
    design: LimitsDesign,
    targets: NDArray[np.float64],
    path: str | os.PathLike[str] | None = None,
    *,
    force: bool = False,
) -> Any:
    """Left: the targets reachable inside the box (grey) and in FTW(C_A) (green), as squares of
    the grid's side (points for a list of targets). Right: each joint's artificial range on its
    limits.

    Args:
        design: The designed limits.
        targets: ``(N, 2)`` targets [m], in the order the design scored them.
        path: A PNG to write, or ``None``.
        force: Replace an existing file.

    Returns:
        The matplotlib Figure.
    """
    fig = new_figure((9.0, 4.2))
    ax, bars = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.2, 1]})
    v = design.verdicts
    size = math.sqrt(design.cell) if design.cell > 0 else None
    for mask, colour, label in (
        (v.healthy & ~v.tolerant, "0.75", "reachable inside the box"),
        (v.tolerant, "tab:green", "failure tolerant"),
    ):
        pts = targets[mask]
        if size is None:
            ax.scatter(pts[:, 0], pts[:, 1], s=12, c=colour, label=label)
            continue
        from matplotlib.collections import PolyCollection

        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * (size / 2)
        squares = pts[:, None, :] + corners[None, :, :]
        ax.add_collection(PolyCollection(squares, facecolors=colour, edgecolors="none"))
        ax.scatter([], [], marker="s", c=colour, label=label)  # the legend's entry
    if len(targets):
        pad = size or 0.0
        ax.set_xlim(targets[:, 0].min() - pad, targets[:, 0].max() + pad)
        ax.set_ylim(targets[:, 1].min() - pad, targets[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right", fontsize=7)
    what = f"{design.area:.4f} m²" if size else f"{design.tolerant} targets"
    ax.set_title(f"FTW {what} ({100 * design.tolerant_share:.1f} % of the box's)", fontsize=9)
    names = list(design.joints)
    y = np.arange(len(names))
    bars.barh(y, np.subtract(design.upper, design.lower), left=design.lower, color="tab:blue")
    bars.set_yticks(y, names)
    bars.set_xlim(-math.pi, math.pi)
    bars.set_xlabel("artificial range [rad]")
    bars.invert_yaxis()
    bars.grid(axis="x", alpha=0.3)
    fig.suptitle(f"ftarm limits ({design.objective})", fontsize=10)
    return finish_figure(fig, True, path, force)
