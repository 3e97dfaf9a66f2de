"""Figure helpers (matplotlib): new figures without pyplot, PNGs written atomically, colour
scales fitted to the data, and grids of panels sized to what they hold.

The figures themselves live beside what they show (``audit/figures.py``,
``workmap/figures.py``, ``failure/figures.py``); these are the pieces they share, and the
3-D map page (:mod:`ftarm.viewer.workmap`) takes its colour scale from here too, so that a
map's page and its PNG colour a value alike.
"""

from __future__ import annotations

import math
import os
import textwrap
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from ftarm.exceptions import InvalidInputError
from ftarm.io.files import atomic_save

#: Colour of a marked value (the ideal, a tolerance) on a colour bar.
MARKER_COLOR = "#c44e52"

#: Ticks of a colour bar closer than this share of its length to the marker are dropped,
#: so that the marker's label never sits on a tick's.
MARKER_GAP = 0.08

#: Colour map of the maps (the PNG and the 3-D page).
MAP_CMAP = "viridis"


@dataclass(frozen=True)
class ColourScale:
    """A linear or logarithmic colour scale and one marked value.

    Attributes:
        vmin: Bottom of the scale (the data's smallest value, unless it is a log scale's
            floor).
        vmax: Top of the scale (the data's largest value).
        marker: A value to mark on the colour bar (the ideal), or ``None``.
        marker_label: What the marker is (``"ideal"``).
        log: Whether the scale is logarithmic (then ``0 < vmin``).
    """

    vmin: float
    vmax: float
    marker: float | None = None
    marker_label: str = "ideal"
    log: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.vmin) and math.isfinite(self.vmax) and self.vmin < self.vmax):
            raise InvalidInputError(
                f"a colour scale needs finite vmin < vmax, got {self.vmin} and {self.vmax}"
            )
        if self.log and self.vmin <= 0:
            raise InvalidInputError(f"a log colour scale needs vmin > 0, got {self.vmin}")
        if self.marker is not None and not math.isfinite(self.marker):
            raise InvalidInputError(f"the marked value must be finite, got {self.marker}")

    @property
    def marker_text(self) -> str:
        """The marker's label, e.g. ``"ideal 0.707"`` (empty without a marker)."""
        if self.marker is None:
            return ""
        return f"{self.marker_label} {self.marker:.3g}"

    @property
    def marker_inside(self) -> bool:
        """Whether the marker lies on the scale (it is drawn there, else named in the label)."""
        return self.marker is not None and self.vmin <= self.marker <= self.vmax

    @property
    def note(self) -> str:
        """Where the marker is when it is off the scale (``"ideal 0.707: above the scale"``),
        else empty."""
        if self.marker is None or self.marker_inside:
            return ""
        side = "above" if self.marker > self.vmax else "below"
        return f"{self.marker_text}: {side} the scale"

    def norm(self) -> Any:
        """The matplotlib ``Normalize`` (or ``LogNorm``) of this scale."""
        from matplotlib.colors import LogNorm, Normalize

        return (LogNorm if self.log else Normalize)(vmin=self.vmin, vmax=self.vmax)

    def position(self, value: float) -> float:
        """Where ``value`` sits on the scale, in [0, 1] (clipped)."""
        if self.log:
            lo, hi, v = math.log(self.vmin), math.log(self.vmax), math.log(max(value, self.vmin))
        else:
            lo, hi, v = self.vmin, self.vmax, value
        return min(max((v - lo) / (hi - lo), 0.0), 1.0)


def data_scale(
    values: Iterable[float],
    marker: float | None = None,
    *,
    marker_label: str = "ideal",
    floor: float | None = None,
) -> ColourScale:
    """The colour scale of ``values``: from their smallest to their largest finite value.

    Args:
        values: The data (NaN and infinite values are left out).
        marker: A value to mark (the ideal), or ``None``.
        marker_label: What the marker is.
        floor: For a log scale, its smallest value: the scale starts at the data's smallest
            value at or above ``floor`` (values below are drawn at the bottom colour).

    Returns:
        The :class:`ColourScale`. Data of one value (or none) get a scale of a little width
        around it, since a scale needs ``vmin < vmax``.
    """
    finite = [float(v) for v in values if math.isfinite(float(v))]
    if floor is not None:
        finite = [max(v, floor) for v in finite]
    lo = min(finite, default=floor if floor is not None else 0.0)
    hi = max(finite, default=lo)
    if hi <= lo:
        pad = max(abs(lo) * 1e-3, 1e-12)
        lo, hi = (lo / (1 + 1e-3), lo * (1 + 1e-3)) if floor is not None else (lo - pad, hi + pad)
    return ColourScale(lo, hi, marker, marker_label, log=floor is not None)


def bar_ticks(scale: ColourScale, count: int = 6) -> list[float]:
    """The ticks of a colour bar of ``scale`` (its marker apart): about ``count`` round values
    on the scale (decades on a log scale), without those closer than :data:`MARKER_GAP` of
    its length to the marker, whose label would sit on theirs."""
    from matplotlib.ticker import LogLocator, MaxNLocator

    locator = LogLocator(numticks=count) if scale.log else MaxNLocator(count)
    ticks = [float(t) for t in locator.tick_values(scale.vmin, scale.vmax)]
    marker = scale.marker if scale.marker_inside else None
    return [
        t
        for t in ticks
        if scale.vmin <= t <= scale.vmax
        and (marker is None or abs(scale.position(t) - scale.position(marker)) > MARKER_GAP)
    ]


def colour_bar(fig: Any, mappable: Any, scale: ColourScale, label: str, **where: Any) -> Any:
    """A colour bar of ``mappable`` with ``scale``'s marker: a line and a tick labelled
    ``"ideal 0.707"`` in :data:`MARKER_COLOR` when it is on the scale (the ticks next to it
    dropped), else the label says where it is.

    Args:
        fig: The figure.
        mappable: What the bar describes (an image drawn with ``scale.norm()``).
        scale: Its scale.
        label: The bar's label.
        where: ``ax=`` or ``cax=`` and other arguments of ``Figure.colorbar``.

    Returns:
        The matplotlib ``Colorbar``.
    """
    bar = fig.colorbar(mappable, **where)
    bar.set_label(label + (f"\n({scale.note})" if scale.note else ""))
    from matplotlib.ticker import NullFormatter, NullLocator

    ticks = bar_ticks(scale)
    texts = [_tick_text(t, scale.log) for t in ticks]
    bar.ax.yaxis.set_minor_locator(NullLocator())
    bar.ax.yaxis.set_minor_formatter(NullFormatter())
    if not scale.marker_inside or scale.marker is None:
        bar.set_ticks(ticks, labels=texts)
        return bar
    marker = scale.marker
    bar.set_ticks([*ticks, marker], labels=[*texts, scale.marker_text])
    bar.ax.axhline(marker, color=MARKER_COLOR, lw=2)
    label_text = bar.ax.yaxis.get_majorticklabels()[-1]
    label_text.set_color(MARKER_COLOR)
    label_text.set_fontweight("bold")
    return bar


def _tick_text(value: float, log: bool) -> str:
    if log:
        exponent = math.log10(value)
        if abs(exponent - round(exponent)) < 1e-9:
            return f"$10^{{{round(exponent)}}}$"
    return f"{value:.3g}"


def panel_grid(count: int, max_cols: int = 4) -> tuple[int, int]:
    """Rows and columns of a grid of ``count`` panels, as even as it gets: at most
    ``max_cols`` columns and the fewest empty places (``7 -> (2, 4)``, ``6 -> (2, 3)``)."""
    rows = max(1, -(-count // max_cols))
    return rows, max(1, -(-count // rows))


def wrap_title(text: str, width: float, fontsize: float = 10.0) -> str:
    """``text`` wrapped to lines that fit ``width`` inches at ``fontsize`` points (each line
    of the text wrapped on its own)."""
    chars = max(20, int(width * 72 / (0.58 * fontsize)))
    return "\n".join(textwrap.fill(line, chars) for line in text.splitlines())


def save_figure(fig: Any, path: str | os.PathLike[str], *, force: bool = False) -> None:
    """Write ``fig`` as a PNG (130 dpi), atomically.

    Raises:
        OutputError: if ``path`` exists (unless ``force``) or cannot be written.
    """
    atomic_save(
        path, lambda handle: fig.savefig(handle, format="png", dpi=130), binary=True, force=force
    )


def new_figure(figsize: tuple[float, float]) -> Any:
    """A new matplotlib Figure with constrained layout, made without pyplot (no backend is
    picked, no window opens).

    Constrained layout places the titles, axis labels, tick labels, colour bars and legends
    outside one another at any number of panels.
    """
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def finish_figure(fig: Any, made: bool, path: str | os.PathLike[str] | None, force: bool) -> Any:
    """Write a figure to ``path`` if given, and return it.

    Figures made by :func:`new_figure` are laid out when drawn; a figure ftarm made
    (``made``) without a layout engine is laid out tightly here.
    """
    if made and fig.get_layout_engine() is None:
        fig.tight_layout()
    if path is not None:
        save_figure(fig, path, force=force)
    return fig
