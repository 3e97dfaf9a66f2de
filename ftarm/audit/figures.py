"""Figures of audits (matplotlib). Kept apart from the maths; imported on demand.

Each function draws into the axes it is given (``ax=``) or into a new figure, and returns the
:class:`matplotlib.figure.Figure`; with ``path`` it also writes a PNG. New figures are made
without pyplot, so nothing here picks a matplotlib backend or opens a window: notebooks
show the returned figure, scripts save it.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from ftarm.audit.audit import TrajectoryAudit, WorkspaceAudit
from ftarm.audit.compare import Comparison
from ftarm.io.figures import finish_figure, new_figure, wrap_title


def _axes(ax: Any, count: int, figsize: tuple[float, float], **grid: Any) -> tuple[Any, list[Any]]:
    """The figure and ``count`` axes to draw in: the caller's, or a new figure's."""
    if ax is None:
        fig = new_figure(figsize)
        made = fig.subplots(1, count, gridspec_kw=grid or None)
        return fig, list(np.atleast_1d(made))
    axes = [ax] if count == 1 and not isinstance(ax, Sequence | np.ndarray) else list(ax)
    if len(axes) != count:
        raise ValueError(f"this figure needs {count} axes, got {len(axes)}")
    return axes[0].figure, axes


def _log_ticks(axis: Any, lo: float, hi: float) -> None:
    """Labels of a log axis that never crowd: matplotlib labels the minor ticks of a range of
    less than a decade or so, and those labels run into one another."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_minor_formatter(NullFormatter())
    if np.log10(hi / lo) < 2:
        axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.2g}"))


def _failure_text(failures: int) -> dict[str, str]:
    """The workspace figure's labels for ``failures`` joints locked at once: for more than one,
    the efficiency is relative to a proven upper bound that a design may not reach (not a
    Givens design's value)."""
    if failures == 1:
        return {
            "worst": "worst-case locked dexterity  min_f  fσ_m  (unitless)",
            "left": "What is left after the worst single failure",
            "ideal": "ideal design (Givens)",
            "efficiency": "efficiency = (worst case / σ_1) / sqrt((n-m)/n)",
            "which": "Which joint's failure hurts most",
            "close": "How close to an ideal fault-tolerant design",
        }
    return {
        "worst": f"worst-case dexterity, {failures} joints locked: min over the sets of σ_m",
        "left": f"What is left after the worst failure of {failures} joints",
        "ideal": "upper bound (not always reachable)",
        "efficiency": f"efficiency = (worst case / σ_1) / sqrt((n'-m)/n'), n' = n - {failures - 1}",
        "which": "Which joints' failure hurts most",
        "close": f"How close to the bound for {failures} failures",
    }


def workspace_figure(
    audit: WorkspaceAudit,
    path: str | os.PathLike[str] | None = None,
    *,
    force: bool = False,
    ax: Any = None,
) -> Any:
    """Distribution of the worst case and efficiency, and per-joint criticality.

    Args:
        audit: The workspace audit.
        path: A PNG to write, or ``None``.
        force: Replace an existing file.
        ax: Three matplotlib axes to draw in (default: a new 15 x 4.6 in figure).

    Returns:
        The matplotlib Figure.
    """
    info = audit.info
    made = ax is None
    fig, axes = _axes(ax, 3, (15, 4.6), width_ratios=[1, 1, 1.1])
    wc = audit.worst_case
    dist = audit.worst_case_distribution
    ax = axes[0]
    positive = wc[wc > 0]
    lo = max(float(positive.min()) if positive.size else 1e-6, 1e-6 * max(float(wc.max()), 1e-12))
    hi = max(float(wc.max()), lo * 10)
    zeros = int(np.sum(wc < lo))
    ax.hist(np.clip(wc, lo, None), bins=np.geomspace(lo, hi, 80), color="#4c72b0", alpha=0.85)
    ax.set_xscale("log")
    _log_ticks(ax.xaxis, lo, hi)
    if zeros:  # a legend entry, so that the legend never covers it
        ax.plot([], [], ls="none", label=f"{zeros} poses at 0 (singular after a failure)")
    ax.axvline(dist.median, color="k", lw=1.5, label=f"median {dist.median:.3f}")
    ax.axvline(dist.percentiles[5], color="k", lw=1, ls=":", label=f"5 % {dist.percentiles[5]:.3f}")
    ax.axvline(
        audit.threshold,
        color="#c44e52",
        lw=1.5,
        ls="--",
        label=f"threshold {audit.threshold:g} ({100 * audit.above_threshold:.0f} % above)",
    )
    text = _failure_text(audit.failures)
    ax.set_xlabel(text["worst"])
    ax.set_ylabel("poses")
    ax.set_title(text["left"])
    ax.legend(fontsize=8)

    ax = axes[1]
    eff = audit.index / audit.ideal if audit.ideal > 0 else np.zeros_like(audit.index)
    top = float(eff.max()) if eff.size else 1.0
    ax.hist(eff, bins=80, range=(0, max(top, 1e-3)), color="#55a868", alpha=0.85)
    med = float(np.median(eff))
    ax.axvline(med, color="k", lw=1.5, label=f"median {med:.3f}")
    ax.axvline(top, color="#55a868", lw=1, ls=":", label=f"best sample {top:.3f}")
    if top >= 0.8:
        ax.axvline(1.0, color="#8172b2", lw=2, label=f"{text['ideal']} = 1")
    else:
        ax.plot([], [], color="#8172b2", lw=2, label=f"{text['ideal']} = 1: off the chart")
    ax.set_xlabel(text["efficiency"])
    ax.set_title(text["close"])
    ax.legend(fontsize=8)

    ax = axes[2]
    counts = audit.critical_counts
    labels = [audit.subset_label(i) for i in range(len(counts))]
    share = 100.0 * counts / audit.samples
    order = np.arange(len(counts))
    bars = ax.barh(order, share, color="#dd8452")
    ax.set_yticks(order, labels, fontsize=8)
    ax.invert_yaxis()
    for bar, value in zip(bars, share, strict=True):
        ax.text(
            bar.get_width() + 0.5,
            bar.get_y() + bar.get_height() / 2,
            f"{value:.1f} %",
            va="center",
            fontsize=8,
        )
    ax.set_xlim(0, max(10.0, float(share.max()) * 1.18))
    ax.set_xlabel("share of poses where this failure is the worst (%)")
    ax.set_title(text["which"])

    fig.suptitle(
        wrap_title(
            f"{info['robot']}: {audit.samples:,} Sobol poses, task {info['task']} "
            f"(m = {len(info['task_rows'])}, n = {len(info['joint_names'])}, "
            f"L = {info['length']} m), "
            f"{audit.failures} locked joint{'s' if audit.failures > 1 else ''}",
            fig.get_figwidth(),
            11,
        ),
        fontsize=11,
    )
    return finish_figure(fig, made, path, force)


def trajectory_figure(
    audit: TrajectoryAudit,
    path: str | os.PathLike[str] | None = None,
    *,
    force: bool = False,
    ax: Any = None,
) -> Any:
    """The worst case against time, coloured by the critical joint.

    Args:
        audit: The trajectory audit.
        path: A PNG to write, or ``None``.
        force: Replace an existing file.
        ax: A matplotlib axes to draw in (default: a new 10 x 4.5 in figure).

    Returns:
        The matplotlib Figure.
    """
    import matplotlib

    made = ax is None
    fig, (ax,) = _axes(ax, 1, (10, 4.5))
    ft = audit.measures
    names = audit.info["joint_names"]
    crit = np.argmin(ft.locked_sigma_min, axis=-1)
    ax.plot(audit.time, ft.worst_case, color="0.6", lw=1, zorder=1)
    cmap = matplotlib.colormaps["tab10"]
    for c in np.unique(crit):
        sel = crit == c
        label = "+".join(names[j] for j in ft.subsets[c])
        ax.scatter(
            audit.time[sel],
            ft.worst_case[sel],
            s=12,
            color=cmap(int(c) % 10),
            label=f"critical: {label}",
            zorder=2,
        )
    w = audit.weakest_step
    ax.annotate(
        f"weakest: {ft.worst_case[w]:.3f}",
        (audit.time[w], ft.worst_case[w]),
        xytext=(10, 20),
        textcoords="offset points",
        arrowprops={"arrowstyle": "->"},
    )
    ax.set_xlabel("time (s)" if audit.has_time else "step")
    ax.set_ylabel("worst-case locked dexterity (unitless)")
    ax.set_ylim(bottom=0)
    ax.set_title(f"{audit.info['robot']} along the trajectory, task {audit.info['task']}")
    ax.legend(fontsize=8, loc="best")
    return finish_figure(fig, made, path, force)


def comparison_figure(
    comparison: Comparison,
    path: str | os.PathLike[str] | None = None,
    *,
    force: bool = False,
    ax: Any = None,
) -> Any:
    """An arm against the ideal design, joint by joint.

    Args:
        comparison: The comparison.
        path: A PNG to write, or ``None``.
        force: Replace an existing file.
        ax: Three matplotlib axes to draw in (default: a new 15 x 4.6 in figure).

    Returns:
        The matplotlib Figure.
    """
    c = comparison
    names = c.info["joint_names"]
    x = np.arange(len(names))
    made = ax is None
    fig, axes = _axes(ax, 3, (15, 4.6))
    ax = axes[0]
    ax.bar(x, c.locked_ratio, color="#4c72b0")
    ax.axhline(c.measures.ideal, color="#8172b2", lw=2, label=f"ideal {c.measures.ideal:.3f}")
    ax.set_title("Dexterity left after each failure,\nfσ_m / σ_1")
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.bar(x, c.measures.range_share, color="#dd8452")
    ax.axhline(c.target_share, color="#8172b2", lw=2, label=f"ideal m/n = {c.target_share:.3f}")
    ax.set_ylim(0, 1.05)
    ax.set_title("Range share R_i\n(too high: the joint is indispensable)")
    ax.legend(fontsize=8)
    ax = axes[2]
    undefined = np.isnan(c.column_angle)
    bars = ax.bar(x, np.degrees(np.where(undefined, 0.0, c.column_angle)), color="#55a868")
    for bar, ratio, none in zip(bars, c.norm_ratio, undefined, strict=True):
        ax.text(
            bar.get_x() + bar.get_width() / 2,
            bar.get_height(),
            "no motion" if none else f"×{ratio:.2f}",
            ha="center",
            va="bottom",
            fontsize=8,
        )
    ax.set_ylim(0, max(1.0, float(np.nanmax(ax.get_ylim()))) * 1.12)  # room for the labels
    ax.set_title(
        f"Nearest ideal design (distance {c.distance:.3f}):\ncolumn angle (deg), norm ratio"
    )
    for ax in axes:
        ax.set_xticks(x, names, rotation=90, fontsize=8)
    fig.suptitle(
        wrap_title(
            f"{c.info['robot']} vs the ideal fault-tolerant design, task {c.info['task']}: "
            f"efficiency {float(c.measures.efficiency):.3f}",
            fig.get_figwidth(),
            11,
        ),
        fontsize=11,
    )
    return finish_figure(fig, made, path, force)
