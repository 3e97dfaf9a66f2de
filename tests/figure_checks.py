"""Checks of drawn figures shared by the figure tests: every label inside the figure and no
two labels overlapping, and the colour scale a figure's colour bar shows."""

from __future__ import annotations

import weakref
from typing import Any

from matplotlib.text import Text


def _hidden_tick_labels(fig: Any) -> set[int]:
    """Ids of tick labels whose tick is outside its axis's view (matplotlib keeps them, does
    not draw them)."""
    hidden: set[int] = set()
    for ax in fig.axes:
        if not ax.get_visible():
            hidden.update(id(t) for t in ax.findobj(Text))
            continue
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            eps = 1e-9 * max(abs(lo), abs(hi), 1.0)
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                if not lo - eps <= tick.get_loc() <= hi + eps:
                    hidden.update({id(tick.label1), id(tick.label2)})
    return hidden


#: Canvases :func:`draw` has drawn (a figure is drawn again only once something in it changed).
_DRAWN: weakref.WeakSet[Any] = weakref.WeakSet()


def draw(fig: Any) -> Any:
    """Draw ``fig`` on an Agg canvas (a figure made without pyplot has none), laying it out;
    the canvas.

    A figure this function drew and that nothing changed since (matplotlib marks a changed
    figure ``stale``) is not drawn again: its boxes are those of that drawing. A figure test's
    checks each need the drawn figure, and a drawing is most of such a test's time.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    if canvas in _DRAWN and not fig.stale:
        return canvas
    canvas.draw()
    _DRAWN.add(canvas)
    return canvas


def drawn_texts(fig: Any) -> list[tuple[str, Any]]:
    """Every text drawn in ``fig`` (visible, not empty, in a visible axes) and its box in
    pixels, after drawing the figure."""
    canvas = draw(fig)
    renderer = canvas.get_renderer()
    hidden = _hidden_tick_labels(fig)
    out = []
    for text in fig.findobj(Text):
        if id(text) in hidden or not text.get_text().strip():
            continue
        if text.get_visible():
            out.append((text.get_text(), text.get_window_extent(renderer)))
    return out


def assert_no_overlapping_labels(fig: Any, slack: float = 0.5) -> None:
    """No two drawn texts of ``fig`` overlap (their boxes, shrunk by ``slack`` pixels), and
    every text lies inside the figure."""
    texts = drawn_texts(fig)
    width, height = fig.canvas.get_width_height()
    for label, box in texts:
        assert box.x0 >= -1 and box.y0 >= -1, f"{label!r} leaves the figure: {box}"
        assert box.x1 <= width + 1 and box.y1 <= height + 1, f"{label!r} leaves the figure: {box}"
    for i, (a, box_a) in enumerate(texts):
        for b, box_b in texts[i + 1 :]:
            overlap = min(box_a.x1, box_b.x1) - max(box_a.x0, box_b.x0) > 2 * slack and (
                min(box_a.y1, box_b.y1) - max(box_a.y0, box_b.y0) > 2 * slack
            )
            assert not overlap, f"{a!r} {box_a} overlaps {b!r} {box_b}"


def colour_bars(fig: Any) -> list[Any]:
    """The colour bars of ``fig``."""
    return [ax._colorbar for ax in fig.axes if getattr(ax, "_colorbar", None) is not None]


def assert_filled(fig: Any, share: float = 0.9) -> None:
    """What ``fig`` draws spans at least ``share`` of its width and of its height (no empty
    margin: the figure is sized to its panels)."""
    canvas = draw(fig)
    box = fig.get_tightbbox(canvas.get_renderer())
    width, height = fig.get_size_inches()
    assert box.width >= share * width, f"drawn {box.width:.2f} of {width:.2f} in wide"
    assert box.height >= share * height, f"drawn {box.height:.2f} of {height:.2f} in high"
