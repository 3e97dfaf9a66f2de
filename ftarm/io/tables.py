"""Per-pose results as a table file: CSV, or Parquet for large audits.

A workspace audit of ten million poses is over a gigabyte of CSV; Parquet (through
``pyarrow``, the optional extra ``ftarm[parquet]``) stores the same table in a fraction of
that, typed, and loads into pandas, polars or DuckDB at once. The columns are the arm's joint
values [rad or m], ``worst_case`` and ``index`` (unitless) and ``critical_joint``: the name
of the critical joint (joint names joined by ``+`` when several lock at once).

:func:`workspace_table` is a sink for :func:`ftarm.audit_workspace`: it writes each chunk as
it comes, into a temporary file renamed into place at the end, so memory stays bounded and an
interrupted run leaves no half-written file.
"""

from __future__ import annotations

import contextlib
import csv
import os
from collections.abc import Callable, Iterator, Sequence
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.defaults import TABLE_FORMATS, TableFormat
from ftarm.exceptions import InvalidInputError, ModelError
from ftarm.io.files import atomic_open

#: The columns after the joint values.
RESULT_COLUMNS = ("worst_case", "index", "critical_joint")

Sink = Callable[[NDArray[np.float64], Any], None]


def table_suffix(format: str) -> str:
    """The file suffix of a table format (``".csv"`` or ``".parquet"``).

    Raises:
        InvalidInputError: for a format that is not one of :data:`TABLE_FORMATS`.
    """
    if format not in TABLE_FORMATS:
        raise InvalidInputError(
            f"unknown table format {format!r}; valid: {', '.join(TABLE_FORMATS)}"
        )
    return f".{format}"


def pyarrow_modules() -> Any:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ModelError(
            "writing Parquet needs pyarrow: pip install 'ftarm[parquet]' (or pyarrow)"
        ) from None
    return pa, pq


@contextlib.contextmanager
def workspace_table(
    path: str | os.PathLike[str],
    joint_names: Sequence[str],
    *,
    failures: int = 1,
    format: TableFormat = "csv",
    force: bool = False,
) -> Iterator[Sink]:
    """Open a workspace table; yields the sink ``sink(Q, chunk)`` that appends a chunk.

    ``chunk`` is what :func:`ftarm.audit_workspace` hands its sink
    (:class:`ftarm.audit.audit.WorkspaceChunk`: ``worst_case``, ``index`` and ``critical``, the
    index of the critical subset in ``itertools.combinations`` order).

    Args:
        path: The file to write.
        joint_names: The arm's joints, the first columns.
        failures: Joints locked at once (names the critical subsets).
        format: ``"csv"`` or ``"parquet"``.
        force: Replace an existing file.

    Raises:
        InvalidInputError: for an unknown format.
        ModelError: for Parquet without pyarrow installed.
        OutputError: if ``path`` exists (unless ``force``) or cannot be written.
    """
    table_suffix(format)
    names = list(joint_names)
    columns = [*names, *RESULT_COLUMNS]
    subsets = combinations(range(len(names)), failures)
    labels = np.array(["+".join(names[j] for j in s) for s in subsets])
    if format == "csv":
        with atomic_open(path, "w", force=force) as handle:
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(columns)

            def write_csv(Q: NDArray[np.float64], chunk: Any) -> None:
                crit = labels[chunk.critical]
                for q, w, ix, lab in zip(Q, chunk.worst_case, chunk.index, crit, strict=True):
                    writer.writerow([*(f"{v:.9g}" for v in q), f"{w:.9g}", f"{ix:.9g}", lab])

            yield write_csv
        return
    pa, pq = pyarrow_modules()
    floats = [*names, "worst_case", "index"]
    schema = pa.schema(
        [*((name, pa.float64()) for name in floats), ("critical_joint", pa.string())]
    )
    with atomic_open(path, "wb", force=force) as handle, pq.ParquetWriter(handle, schema) as out:

        def write_parquet(Q: NDArray[np.float64], chunk: Any) -> None:
            arrays = [pa.array(np.asarray(Q[:, i], dtype=float)) for i in range(len(names))]
            arrays += [
                pa.array(np.asarray(chunk.worst_case, dtype=float)),
                pa.array(np.asarray(chunk.index, dtype=float)),
                pa.array(labels[chunk.critical].tolist(), type=pa.string()),
            ]
            out.write_table(pa.Table.from_arrays(arrays, schema=schema))

        yield write_parquet


def read_workspace_table(path: str | os.PathLike[str]) -> dict[str, NDArray[Any]]:
    """Read a workspace table back: column name -> array (floats; names for the critical joint).

    The format follows the suffix (``.parquet``, else CSV).
    """
    file = Path(path)
    if file.suffix == ".parquet":
        _, pq = pyarrow_modules()
        table = pq.read_table(file)
        return {name: table.column(name).to_numpy() for name in table.column_names}
    with file.open(newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    head, body = rows[0], rows[1:]
    out: dict[str, NDArray[Any]] = {}
    for i, name in enumerate(head):
        values = [r[i] for r in body]
        out[name] = np.array(values) if name == "critical_joint" else np.array(values, dtype=float)
    return out
