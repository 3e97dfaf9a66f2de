"""Plain-text tables for the terminal (the CLI's only formatting helper)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


def format_cell(value: Any, digits: int = 6) -> str:
    """Format one table cell: floats with ``digits`` significant digits (NaN, a value that is
    not defined, as ``-``), the rest as text."""
    import numpy as np  # not at import time: ``ftarm --help`` does not need NumPy

    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if np.isnan(v):
            return "-"
        if v == 0.0:
            return "0"
        if 1e-4 <= abs(v) < 1e6:
            return f"{v:.{digits}f}".rstrip("0").rstrip(".") if digits > 0 else f"{v:.0f}"
        return f"{v:.{max(digits - 3, 1)}e}"
    return str(value)


def format_table(head: Sequence[str], rows: Sequence[Sequence[Any]], digits: int = 6) -> str:
    """Align ``rows`` under ``head``: text left-aligned, numbers right-aligned."""
    import numpy as np

    cells = [[format_cell(v, digits) for v in row] for row in rows]
    numeric = [
        all(isinstance(row[i], (int, float, np.number)) for row in rows) if rows else False
        for i in range(len(head))
    ]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(head)]

    def line(values: Sequence[str]) -> str:
        parts = [
            v.rjust(w) if num else v.ljust(w)
            for v, w, num in zip(values, widths, numeric, strict=True)
        ]
        return "  ".join(parts).rstrip()

    out = [line(list(head)), line(["-" * w for w in widths])]
    out.extend(line(r) for r in cells)
    return "\n".join(out)
