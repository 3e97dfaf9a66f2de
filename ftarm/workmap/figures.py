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

from ftarm.io.files import atomic_save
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


def map_figure(
    workmap: WorkMap, path: str | os.PathLike[str] | None = None, *, force: bool = False
) -> Any:
    """Draw the map: horizontal slices at several heights and a vertical slice through the
    base (x-z plane), one colour scale from 0 with the ideal marked, unreachable cells blank,
    the best cell starred.

    Args:
        workmap: The map.
        path: Write the figure there as a PNG (130 dpi), atomically.
        force: Replace an existing file.

    Returns:
        The :class:`matplotlib.figure.Figure`.
    """
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    g = workmap.grid
    nx, ny, nz = g.shape
    values = np.where(workmap.reachable, workmap.value, np.nan).reshape(nx, ny, nz)
    layers = slice_heights(workmap)
    top = float(np.nanmax(values)) if not workmap.empty else 1.0
    vmax = max(top, workmap.ideal, 1e-12)
    cmap = colormaps["viridis"].with_extremes(bad="white")
    panels = len(layers) + 1
    cols = min(4, panels)
    rows = -(-panels // cols)
    fig = Figure(figsize=(4.1 * cols + 1.2, 3.9 * rows + 0.6))
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    x0, y0, z0 = g.origin
    x1, y1, z1 = (g.origin[a] + g.size * g.shape[a] for a in range(3))
    best = workmap.best_cell
    bijk = None if best is None else [int(v) for v in g.ijk(best)]
    image = None
    for ax, k in zip(axes, layers, strict=False):
        image = ax.imshow(
            values[:, :, k].T,
            origin="lower",
            extent=(x0, x1, y0, y1),
            cmap=cmap,
            vmin=0.0,
            vmax=vmax,
            interpolation="nearest",
        )
        ax.set_title(f"z = {z0 + g.size * (k + 0.5):.3f} m", fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        _base(ax, (x0, x1, y0, y1), "+")
        if best is not None and bijk is not None and bijk[2] == k:
            _star(ax, g.lower(best)[:2] + 0.5 * g.size)
    ax = axes[len(layers)]
    j = base_row(workmap)
    image = ax.imshow(
        values[:, j, :].T,
        origin="lower",
        extent=(x0, x1, z0, z1),
        cmap=cmap,
        vmin=0.0,
        vmax=vmax,
        interpolation="nearest",
    )
    ax.set_title(f"vertical slice y = {y0 + g.size * (j + 0.5):.3f} m (base)", fontsize=10)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    _base(ax, (x0, x1, z0, z1), "^")
    if best is not None and bijk is not None and bijk[1] == j:
        centre = g.lower(best) + 0.5 * g.size
        _star(ax, np.array([centre[0], centre[2]]))
    for extra in axes[panels:]:
        extra.set_visible(False)
    bar = fig.colorbar(image, ax=list(axes[:panels]), shrink=0.9, pad=0.02)
    label = "worst case  min_f fσ_m" if workmap.objective == "worst-case" else "index"
    bar.set_label(f"best {label} in the cell (unitless)")
    bar.ax.axhline(workmap.ideal, color="#c44e52", lw=2)
    bar.ax.text(
        1.6,
        workmap.ideal,
        f"ideal {workmap.ideal:.3f}",
        color="#c44e52",
        fontsize=8,
        va="center",
        transform=bar.ax.get_yaxis_transform(),
    )
    fig.suptitle(_title(workmap), fontsize=11)
    if path is not None:
        atomic_save(path, lambda h: fig.savefig(h, format="png", dpi=130), binary=True, force=force)
    return fig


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
