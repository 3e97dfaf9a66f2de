"""The figure of a workspace map (matplotlib): slices of the cells on one colour scale.

Kept apart from the maths (:mod:`ftarm.workmap`) and imported on demand. Like
:mod:`ftarm.audit.figures`, it makes its figure without pyplot (no backend is chosen, no window
opens) and returns it; with ``path`` it also writes a PNG atomically.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.io.figures import (
    MAP_CMAP,
    ColourScale,
    colour_bar,
    data_scale,
    finish_figure,
    new_figure,
    panel_grid,
    wrap_title,
)
from ftarm.workmap import WorkMap

#: Horizontal slices drawn at most.
MAX_SLICES = 6


def slice_heights(workmap: WorkMap, count: int = MAX_SLICES) -> list[int]:
    """The z layers to draw: evenly spread over the layers with a reachable cell, always
    including the best cell's."""
    nx, ny, nz = workmap.grid.shape
    grid = workmap.reachable.reshape(nx, ny, nz)
    layers = [k for k in range(nz) if grid[:, :, k].any()] or list(range(nz))
    pick = {layers[round(i)] for i in np.linspace(0, len(layers) - 1, min(count, len(layers)))}
    best = workmap.best_cell
    if best is not None:
        pick.add(int(workmap.grid.ijk(best)[2]))
        while len(pick) > count:
            pick.discard(min(p for p in pick if p != int(workmap.grid.ijk(best)[2])))
    return sorted(pick)


def base_row(workmap: WorkMap) -> int:
    """The y row of cells holding the base's origin (the nearest row when outside)."""
    g = workmap.grid
    j = int(np.floor((0.0 - g.origin[1]) / g.size))
    return min(max(j, 0), g.shape[1] - 1)


def map_scale(workmap: WorkMap) -> ColourScale:
    """The colour scale of a map: from its smallest to its largest reachable value, the
    ideal marked (the PNG and the 3-D page of :func:`ftarm.viewer.draw_map` share it)."""
    ideal = workmap.ideal if workmap.unit == "unitless" else None  # no bound in m/s
    return data_scale(workmap.value[workmap.reachable], ideal)


def map_figure(
    workmap: WorkMap,
    path: str | os.PathLike[str] | None = None,
    *,
    force: bool = False,
    slices: int = MAX_SLICES,
) -> Any:
    """Draw the map: horizontal slices at several heights and a vertical slice through the
    base (x-z plane), on one colour scale from the map's smallest to its largest value
    (:func:`map_scale`) with the ideal marked on the bar, unreachable cells blank, the best
    cell starred.

    Args:
        workmap: The map.
        path: Write the figure there as a PNG (130 dpi), atomically.
        force: Replace an existing file.
        slices: Horizontal slices drawn at most (0: the vertical slice only).

    Returns:
        The :class:`matplotlib.figure.Figure`.
    """
    from matplotlib import colormaps

    g = workmap.grid
    nx, ny, nz = g.shape
    values = np.where(workmap.reachable, workmap.value, np.nan).reshape(nx, ny, nz)
    layers = slice_heights(workmap, slices) if slices > 0 else []
    scale = map_scale(workmap)
    cmap = colormaps[MAP_CMAP].with_extremes(bad="white")
    x0, y0, z0 = g.origin
    x1, y1, z1 = (g.origin[a] + g.size * g.shape[a] for a in range(3))
    panels = len(layers) + 1
    rows, cols = panel_grid(panels)
    fig = new_figure(_figure_size(rows, cols, (x1 - x0, y1 - y0, z1 - z0)))
    axes = list(np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel())
    best = workmap.best_cell
    bijk = None if best is None else [int(v) for v in g.ijk(best)]
    style = {"origin": "lower", "cmap": cmap, "norm": scale.norm(), "interpolation": "nearest"}
    for ax, k in zip(axes, layers, strict=False):
        ax.imshow(values[:, :, k].T, extent=(x0, x1, y0, y1), **style)
        ax.set_title(f"z = {z0 + g.size * (k + 0.5):.3f} m", fontsize=10)
        _labels(ax, "x [m]", "y [m]")
        _base(ax, (x0, x1, y0, y1), "+")
        if best is not None and bijk is not None and bijk[2] == k:
            _star(ax, g.lower(best)[:2] + 0.5 * g.size)
    image = _vertical(axes[len(layers)], workmap, values, style)
    for extra in axes[panels:]:
        extra.set_visible(False)
    labels = {"worst-case": "worst case  min_f fσ_m", "free-swinging": "free-swinging σ_m"}
    label = labels.get(workmap.objective, workmap.objective)
    colour_bar(
        fig,
        image,
        scale,
        f"best {label} in the cell ({workmap.unit})",
        ax=axes[:panels],
        shrink=0.9 if rows > 1 else 1.0,
        aspect=25 if rows > 1 else 15,
    )
    fig.suptitle(wrap_title(_title(workmap), fig.get_figwidth(), 11), fontsize=11)
    return finish_figure(fig, True, path, force)


def _vertical(ax: Any, workmap: WorkMap, values: NDArray[np.float64], style: dict) -> Any:
    """The vertical slice (x-z) through the base's row of cells; its image."""
    g = workmap.grid
    x0, y0, z0 = g.origin
    x1, z1 = (g.origin[a] + g.size * g.shape[a] for a in (0, 2))
    j = base_row(workmap)
    image = ax.imshow(values[:, j, :].T, extent=(x0, x1, z0, z1), **style)
    ax.set_title(f"vertical slice y = {y0 + g.size * (j + 0.5):.3f} m (base)", fontsize=10)
    _labels(ax, "x [m]", "z [m]")
    _base(ax, (x0, x1, z0, z1), "^")
    best = workmap.best_cell
    if best is not None and int(g.ijk(best)[1]) == j:
        centre = g.lower(best) + 0.5 * g.size
        _star(ax, np.array([centre[0], centre[2]]))
    return image


def _figure_size(rows: int, cols: int, span: tuple[float, float, float]) -> tuple[float, float]:
    """A figure size [in] that fits ``rows x cols`` panels of the slices' aspect (the
    horizontal ones' ``y / x`` and the vertical one's ``z / x``), a colour bar and the title."""
    width = 3.2
    aspect = min(max(max(span[1], span[2]) / max(span[0], 1e-12), 0.45), 1.6)
    return (cols * (width + 0.75) + 1.6, rows * (width * aspect + 0.8) + 0.9)


def _labels(ax: Any, x: str, y: str) -> None:
    ax.set_xlabel(x)
    ax.set_ylabel(y)


def _base(ax: Any, extent: tuple[float, float, float, float], marker: str) -> None:
    """Mark the base's origin when it lies in the slice; keep the axes on the cells."""
    x0, x1, y0, y1 = extent
    if x0 <= 0.0 <= x1 and y0 <= 0.0 <= y1:
        ax.plot([0.0], [0.0], marker=marker, color="k", ms=9, mew=1.5)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)


def _star(ax: Any, xy: NDArray[np.float64]) -> None:
    ax.plot([xy[0]], [xy[1]], marker="*", color="#c44e52", ms=16, mec="white", mew=1.0)


def _title(workmap: WorkMap) -> str:
    info = workmap.info
    best = workmap.best_cell
    head = (
        f"{info['robot']}: {workmap.objective} over {workmap.reachable_count} reachable "
        f"cells of {workmap.grid.size:g} m, task {info['task']}, {workmap.failures} failure(s)"
    )
    if best is None:
        return head + " (empty map)"
    c = workmap.grid.lower(best) + 0.5 * workmap.grid.size
    return (
        head + f"\nbest {workmap.value[best]:.4f} at ({c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f}) m "
        "(star); + / ^: the base; blank: unreachable"
    )
