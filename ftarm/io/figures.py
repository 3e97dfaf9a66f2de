"""Figure helpers (matplotlib): new figures without pyplot, and PNGs written atomically.

The figures themselves live beside what they show (``audit/figures.py``,
``workmap/figures.py``, ``failure/figures.py``); these are the pieces they share.
"""

from __future__ import annotations

import os
from typing import Any

from ftarm.io.files import atomic_save


def save_figure(fig: Any, path: str | os.PathLike[str], *, force: bool = False) -> None:
    """Write ``fig`` as a PNG (130 dpi), atomically.

    Raises:
        OutputError: if ``path`` exists (unless ``force``) or cannot be written.
    """
    atomic_save(
        path, lambda handle: fig.savefig(handle, format="png", dpi=130), binary=True, force=force
    )


def new_figure(figsize: tuple[float, float]) -> Any:
    """A new matplotlib Figure, made without pyplot (no backend is picked, no window opens)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def finish_figure(fig: Any, made: bool, path: str | os.PathLike[str] | None, force: bool) -> Any:
    """Lay out a figure ftarm made (``made``), write it to ``path`` if given, and return it."""
    if made:
        fig.tight_layout()
    if path is not None:
        save_figure(fig, path, force=force)
    return fig
