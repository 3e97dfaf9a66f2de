"""CSV text of what the arm can do after a failure: reach verdicts, witnesses, plans.

Numbers have 9 significant digits, as the workspace tables (:mod:`ftarm.io.tables`); a cell that
does not apply is empty. docs/cli.md lists the columns.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ftarm.failure.reach import ReachResult

if TYPE_CHECKING:
    from ftarm.failure.plan import PlanResult


def _number(value: float) -> str:
    return f"{value:.9g}"


def _text(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def reach_csv(result: ReachResult, probabilities: Sequence[float] | None = None) -> str:
    """One row per target: its coordinates, ``reachable``, ``tolerant``, ``verdict`` (of an
    unreachable target: ``search`` or ``certified``), ``stranded_by`` (the stranding joints,
    space-separated), one ``JOINT_stranded`` column per joint (its stranding intervals as
    ``lo:hi:verdict``, space-separated) and the healthy witness (one column per joint). The
    effort of a ``search`` verdict is in the JSON (``search``). With ``probabilities`` (one
    per target), a last column ``probability``: P(complete | target)."""
    names = list(result.info["joint_names"])
    header = [
        *result.columns,
        "reachable",
        "tolerant",
        "verdict",
        "stranded_by",
        *[f"{n}_stranded" for n in names],
        *names,
        *(["probability"] if probabilities is not None else []),
    ]
    rows = []
    for t in result.targets:
        stranded = {j.joint: zip(j.intervals, j.verdicts, strict=True) for j in t.stranded_by}
        rows.append(
            [
                *[_number(v) for v in t.target],
                str(t.reachable).lower(),
                str(t.tolerant).lower(),
                t.verdict or "",
                " ".join(names[j] for j in stranded),
                *[
                    " ".join(f"{_number(a)}:{_number(b)}:{v}" for (a, b), v in stranded.get(f, ()))
                    for f in range(len(names))
                ],
                *([_number(v) for v in t.witness] if t.witness is not None else [""] * len(names)),
            ]
        )
    if probabilities is not None:
        for row, value in zip(rows, probabilities, strict=True):
            row.append(_number(float(value)))
    return _text(header, rows)


def witness_csv(result: ReachResult) -> str:
    """One row per verdict: ``target`` (0-based, file order), ``locked_joint`` (``healthy``
    for the healthy arm), ``angle`` (empty when healthy), ``reachable``, then the witness pose
    (one column per joint; empty when unreachable)."""
    names = list(result.info["joint_names"])
    rows: list[list[str]] = []
    for i, t in enumerate(result.targets):
        pose = [""] * len(names) if t.witness is None else [_number(v) for v in t.witness]
        rows.append([str(i), "healthy", "", str(t.reachable).lower(), *pose])
        for j in t.joints:
            for angle, ok, q in zip(j.angles, j.reachable, j.witnesses, strict=True):
                cells = [_number(v) for v in q] if ok else [""] * len(names)
                rows.append([str(i), names[j.joint], _number(angle), str(bool(ok)).lower(), *cells])
    return _text(["target", "locked_joint", "angle", "reachable", *names], rows)


def trajectory_csv(time: np.ndarray, Q: np.ndarray, names: Sequence[str]) -> str:
    """A trajectory as ``ftarm audit --trajectory`` reads it: ``time`` [s], then the joints."""
    rows = [[_number(t), *[_number(v) for v in q]] for t, q in zip(time, Q, strict=True)]
    return _text(["time", *names], rows)


def recovery_csv(result: PlanResult) -> str:
    """One row per injected failure: ``motion`` (``planned``, ``minimum_norm`` or, when
    planned, ``recoverability``), ``joint``, ``time`` [s], ``locked_at`` [rad or m], ``error``
    (largest tip error on the rest of the path [m]), ``recoverable``, ``reason`` (why not:
    ``tip error``, ``orientation error`` or ``not clear``; empty when recoverable)."""
    names = result.info["joint_names"]
    rows = []
    cfg = result.settings
    for label, motion in result.motions.items():
        rec = motion.recovery
        reasons = rec.reasons(cfg.recovery_tolerance, cfg.recovery_orientation_tolerance)
        for f in range(len(names)):
            for k, t in enumerate(rec.times):
                rows.append(
                    [
                        label,
                        names[f],
                        _number(t),
                        _number(rec.locked_at[f, k]),
                        _number(rec.error[f, k]),
                        str(bool(rec.recoverable[f, k])).lower(),
                        reasons[f][k],
                    ]
                )
    columns = ["motion", "joint", "time", "locked_at", "error", "recoverable", "reason"]
    return _text(columns, rows)
