"""Figures of what the arm can do after a failure: reach maps and the recoverability heat map.

As :mod:`ftarm.audit.figures`: each function draws into new axes (no pyplot, no backend chosen),
returns the :class:`matplotlib.figure.Figure`, and with ``path`` writes a PNG atomically.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ftarm.failure.reach import ReachResult, TargetReach
from ftarm.io.figures import (
    colour_bar,
    data_scale,
    finish_figure,
    new_figure,
    panel_grid,
    wrap_title,
)

if TYPE_CHECKING:
    from ftarm.failure.plan import PlanResult

#: Colours of the reach categories: failure tolerant, and unreachable by the healthy arm.
TOLERANT_COLOR = "#55a868"
UNREACHABLE_COLOR = "#d9d9d9"

#: Most horizontal slices drawn of a 3-D region.
MAX_SLICES = 6


def joint_colors(n: int) -> list[Any]:
    """One colour per joint (tab10 without its green, which means tolerant)."""
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    picks = [i for i in range(10) if i != 2]
    return [cmap(picks[j % len(picks)]) for j in range(n)]


def categories(result: ReachResult) -> NDArray[np.int64]:
    """Per target: -2 unreachable, -1 failure tolerant, else the joint whose lock strands
    most of its range there."""
    out = np.empty(len(result.targets), dtype=np.int64)
    for i, t in enumerate(result.targets):
        out[i] = _category(result, t)
    return out


def _category(result: ReachResult, t: TargetReach) -> int:
    if not t.reachable:
        return -2
    if t.tolerant:
        return -1
    shares = [
        j.stranded_length / max(result.ranges[j.joint].span, 1e-300) if j.intervals else -1.0
        for j in t.joints
    ]
    return int(np.argmax(shares))


def _rgba(cats: NDArray[np.int64], n: int) -> NDArray[np.float64]:
    from matplotlib.colors import to_rgba

    colors = joint_colors(n)
    table = {-2: to_rgba(UNREACHABLE_COLOR), -1: to_rgba(TOLERANT_COLOR)}
    return np.array([table[c] if c < 0 else to_rgba(colors[c]) for c in cats])


def reach_figure(
    result: ReachResult,
    path: str | os.PathLike[str] | None = None,
    *,
    force: bool = False,
) -> Any:
    """Targets coloured by failure tolerant / stranded by a joint, and which joint strands most.

    Targets on a region's grid are drawn as slices (horizontal ones at up to
    :data:`MAX_SLICES` heights and a vertical one through the base, as the map's figure);
    other targets as points in the x-y and x-z planes. A target stranded by several joints
    takes the colour of the one whose lock strands most of its range.

    Args:
        result: The reach result.
        path: A PNG to write, or ``None``.
        force: Replace an existing file.

    Returns:
        The matplotlib Figure.
    """
    names = result.info["joint_names"]
    cats = categories(result)
    rgba = _rgba(cats, len(names))
    linear = [c for c in result.columns if c in ("x", "y", "z")]
    levels, panels = _panels(result, linear)
    rows, cols = panel_grid(panels)
    fig = new_figure((max(3.6 * cols, 7.5), 3.5 * rows + 1.5))
    axes = list(np.atleast_1d(fig.subplots(rows, cols)).ravel())
    for ax in axes[panels:]:
        ax.set_visible(False)
    axes = axes[:panels]
    if result.grid is not None:
        _draw_region(axes, result.grid, rgba, levels, linear)
    else:
        pts = np.array([t.target for t in result.targets]).reshape(len(result.targets), -1)
        _draw_points(axes, pts, rgba, linear)
    _legend(fig, cats, names)
    _stranding_bars(axes[-1], result)
    fig.suptitle(wrap_title(_reach_title(result), fig.get_figwidth(), 10), fontsize=10)
    return finish_figure(fig, True, path, force)


def _panels(result: ReachResult, linear: list[str]) -> tuple[list[int], int]:
    """The slice heights of a 3-D region (grid indices) and the number of panels."""
    grid = result.grid
    if grid is not None and len(grid.shape) == 3:
        nz = grid.shape[2]
        levels = sorted({round(float(v)) for v in np.linspace(0, nz - 1, min(nz, MAX_SLICES))})
        return levels, len(levels) + 2
    if grid is not None or len(linear) < 3:
        return [], 2
    return [], 3


def _draw_region(
    axes: list[Any], grid: Any, rgba: Any, levels: list[int], linear: list[str]
) -> None:
    """A region's cells: horizontal slices at ``levels`` and an x-z slice through the base's
    axis (3-D), or the one plane (2-D)."""
    image = rgba.reshape(*grid.shape, 4)
    if len(grid.shape) != 3:
        _slice(axes[0], image, grid.origin, grid.size, tuple(linear))
        return
    for ax, k in zip(axes, levels, strict=False):
        _slice(ax, image[:, :, k], grid.origin[:2], grid.size, ("x", "y"))
        ax.set_title(f"z = {grid.origin[2] + (k + 0.5) * grid.size:.3f} m", fontsize=9)
    j = int(np.argmin(np.abs(grid.origin[1] + (np.arange(grid.shape[1]) + 0.5) * grid.size)))
    ax = axes[len(levels)]
    _slice(ax, image[:, j, :], (grid.origin[0], grid.origin[2]), grid.size, ("x", "z"))
    ax.set_title(f"y = {grid.origin[1] + (j + 0.5) * grid.size:.3f} m", fontsize=9)


def _draw_points(axes: list[Any], pts: Any, rgba: Any, linear: list[str]) -> None:
    """Targets off a grid as points in the x-y (and x-z) plane, the far ones drawn first."""
    pairs = [(0, 1)] if len(linear) < 3 else [(0, 1), (0, 2)]
    for ax, (a, b) in zip(axes, pairs, strict=False):
        order = np.argsort(pts[:, 3 - a - b]) if len(linear) == 3 else np.arange(len(pts))
        ax.scatter(pts[order, a], pts[order, b], c=rgba[order], s=18, edgecolors="0.4", lw=0.3)
        ax.set_xlabel(f"{linear[a]} (m)")
        ax.set_ylabel(f"{linear[b]} (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"targets, {linear[a]}-{linear[b]} plane", fontsize=9)


def _reach_title(result: ReachResult) -> str:
    """The figure's title: the failure-tolerant share and the narrowed lock ranges."""
    share = result.tolerant_share
    narrowed = [f"{r.name} {r.lower:.2f}:{r.upper:.2f}" for r in result.ranges if r.narrowed]
    return (
        f"{result.info['robot']}, task {result.info['task']}: {result.tolerant_count} of "
        f"{result.reachable_count} reachable targets failure tolerant"
        + ("" if share is None else f" ({100 * share:.1f} %)")
        + "; any joint locked anywhere in its lock range"
        + (f" (narrowed: {', '.join(narrowed)})" if narrowed else " (its limits)")
    )


def _slice(
    ax: Any, image: NDArray[np.float64], lower: Any, size: float, axes: tuple[str, ...]
) -> None:
    """One slice of the grid (``image`` indexed [first axis, second axis, rgba])."""
    nx, ny = image.shape[:2]
    extent = (lower[0], lower[0] + nx * size, lower[1], lower[1] + ny * size)
    ax.imshow(np.swapaxes(image, 0, 1), origin="lower", extent=extent, interpolation="nearest")
    ax.set_xlabel(f"{axes[0]} (m)")
    ax.set_ylabel(f"{axes[1]} (m)")


def _legend(fig: Any, cats: NDArray[np.int64], names: list[str]) -> None:
    """The categories' legend, outside the panels (below them)."""
    from matplotlib.patches import Patch

    colors = joint_colors(len(names))
    handles = [
        Patch(color=TOLERANT_COLOR, label=f"failure tolerant ({int(np.sum(cats == -1))})"),
        Patch(color=UNREACHABLE_COLOR, label=f"unreachable ({int(np.sum(cats == -2))})"),
    ]
    for j, name in enumerate(names):
        count = int(np.sum(cats == j))
        if count:
            handles.append(Patch(color=colors[j], label=f"stranded most by {name} ({count})"))
    across = max(1, min(len(handles), int(fig.get_figwidth() // 2.7)))  # ~2.7 in an entry
    fig.legend(handles=handles, fontsize=8, loc="outside lower center", ncols=across)


def _stranding_bars(ax: Any, result: ReachResult) -> None:
    names = result.info["joint_names"]
    reach = max(result.reachable_count, 1)
    counts = np.array(result.stranded_counts(), dtype=float)
    shares = np.array(result.stranded_angle_share())
    x = np.arange(len(names))
    ax.bar(x, 100 * counts / reach, color=joint_colors(len(names)), alpha=0.9)
    for xi, (c, s) in enumerate(zip(counts, shares, strict=True)):
        ax.text(xi, 100 * c / reach, f"{100 * s:.0f} %", ha="center", va="bottom", fontsize=7)
    ax.set_xticks(x, names, rotation=90, fontsize=8)
    ax.set_ylim(0, 112)
    ax.set_ylabel("reachable targets it strands (%)")
    ax.set_title("Which joint strands most\n(label: mean share of its lock range)", fontsize=9)


def recovery_figure(
    result: PlanResult,
    path: str | os.PathLike[str] | None = None,
    *,
    force: bool = False,
) -> Any:
    """Heat maps of the failure injection (joint x time, colour = largest tip error on the
    rest of the path) for the planned and the minimum-norm motion, and the worst case along
    the path.

    Args:
        result: The plan result.
        path: A PNG to write, or ``None``.
        force: Replace an existing file.

    Returns:
        The matplotlib Figure.
    """
    names = result.info["joint_names"]
    fig = new_figure((15, 5.4))
    axes = list(fig.subplots(1, 3, gridspec_kw={"width_ratios": [1, 1, 1.25]}))
    motions = (result.planned, result.minimum_norm)
    tol = result.recovery_tolerance
    floor = max(tol / 100, 1e-9)
    errors = np.concatenate([np.ravel(m.recovery.error) for m in motions])
    scale = data_scale(errors, tol, marker_label="tolerance", floor=floor)
    image = None
    for ax, motion, label in zip(axes, motions, ("planned", "minimum-norm"), strict=False):
        rec = motion.recovery
        err = np.maximum(rec.error, floor)
        t = rec.times
        dt = (t[1] - t[0]) if len(t) > 1 else 1.0
        image = ax.imshow(
            err,
            aspect="auto",
            origin="upper",
            cmap="magma_r",
            norm=scale.norm(),
            extent=(t[0] - dt / 2, t[-1] + dt / 2, len(names) - 0.5, -0.5),
            interpolation="nearest",
        )
        bad = np.argwhere(~rec.recoverable)
        ax.scatter(t[bad[:, 1]], bad[:, 0], marker="x", s=14, color="#4c72b0", lw=0.8)
        ax.set_yticks(range(len(names)), names if ax is axes[0] else [], fontsize=8)
        ax.set_xlabel("failure time (s)")
        ax.set_title(
            f"{label}: {100 * motion.recoverable_share:.0f} % recoverable\n"
            f"(x: tip error above {1000 * tol:g} mm)",
            fontsize=9,
        )
    if image is not None:
        colour_bar(fig, image, scale, "largest tip error on\nthe rest of the path (m)", ax=axes[:2])
    ax = axes[2]
    for motion, label, color in zip(
        motions, ("planned", "minimum-norm"), ("#4c72b0", "#dd8452"), strict=True
    ):
        ax.plot(
            result.time,
            motion.worst_case,
            color=color,
            lw=1.6,
            label=f"{label} (min {motion.worst_case_min:.4f})",
        )
    ax.set_ylim(bottom=0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("worst-case locked dexterity (unitless)")
    ax.set_title("Worst case along the path", fontsize=9)
    ax.legend(fontsize=8)
    fig.suptitle(
        f"{result.info['robot']}, task {result.info['task']}: a joint fails at time t and "
        "locks; the others finish the path",
        fontsize=10,
    )
    return finish_figure(fig, True, path, force)
