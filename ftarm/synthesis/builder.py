r"""Synthesis: a real, loadable arm whose nominal pose is an optimal fault-tolerant design.

The optimal designs for one failure are the Jacobians with orthonormal rows (up to scale) and
equal column norms: every one is a fixed point of the Givens sweeps, so the family is "the
Givens designs from any start, in any column order and sign". :mod:`ftarm.synthesis.realisability`
finds
members that revolute joints can realise, as joint axes (lines) at the nominal pose;
:mod:`ftarm.synthesis.dh` turns the lines into a serial chain in modified DH parameters. Among the
many
realisations the family search prefers sensible ones:

1. **Links**: every straight piece of a link (the DH lengths :math:`a_i`, :math:`|d_i|` and the
   tool offset) is either exactly zero (intersecting axes, no offset) or at least
   ``min_link`` of the reach, and no two consecutive axes coincide. Per design, the chain
   orders that meet this and give the shortest skeleton (the most compact arms) are kept.
   The bodies of links that are not neighbours must be at least the pose search's default
   clearance apart (10 mm) at the nominal pose (:mod:`ftarm.synthesis.shape`).
2. **Neighbourhood**: the largest radius r [rad] such that the efficiency stays at least
   :data:`LEVEL` along every one of :data:`DIRECTIONS` fixed directions in joint space out to
   r from the nominal pose (the first crossing along each ray, found on a grid and refined by
   bisection; an estimate from above of the largest such ball).
3. **Workspace**: the median worst case over :data:`WORKSPACE_SAMPLES` Sobol poses within
   the limits (unitless, with the arm's own L).

The arm with the largest neighbourhood wins; neighbourhoods within :data:`RADIUS_TIE` of the
largest count as tied, and the workspace median decides among them.

The search is batched and pure: :func:`evaluate_design` depends only on its
:class:`DesignTask` (a frozen record of plain values), so a distributed executor can map it
over the designs in any order and chunking; :func:`synthesize` takes such a ``map``.
"""

from __future__ import annotations

import functools
import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.checks import is_count
from ftarm.defaults import DEFAULT_CLEARANCE
from ftarm.designs.givens import givens_design
from ftarm.designs.two_failures import search_two_failures, two_failure_design
from ftarm.exceptions import InvalidInputError, suggest
from ftarm.executor import Executor, resolve
from ftarm.measures.locked import FaultTolerance, fault_tolerance, ideal_worst_case
from ftarm.synthesis.dh import ZERO_LENGTH, AxisLines, Chain, chain_from_lines, closest_points
from ftarm.synthesis.realisability import (
    ATTEMPTS,
    EXACT_RESIDUAL,
    SYNTHESIS_TASKS,
    Parametrisation,
    best_realisable,
    forced_sigma2,
    planar_lines,
    pose_equations_minimum,
    pose_parameters,
    position_lines,
    solve_optimal,
    task_rows,
)
from ftarm.synthesis.shape import self_clearance

#: Efficiency that bounds the neighbourhood of the nominal pose.
LEVEL = 0.9

#: Fixed directions in joint space along which the neighbourhood is measured.
DIRECTIONS = 64

#: Grid step [rad], steps per batch and largest radius [rad] of the neighbourhood search.
RADIUS_STEP = 0.02
RADIUS_BLOCK = 8
RADIUS_MAX = 2.0

#: Neighbourhoods within this fraction of the largest count as tied.
RADIUS_TIE = 0.05

#: Sobol poses of the workspace median.
WORKSPACE_SAMPLES = 1024

#: Default shortest nonzero link piece, as a fraction of the reach.
MIN_LINK_FRACTION = 0.05

#: Designs tried, per kind of task: cheap exact designs, or max-min searches.
DESIGNS_EXACT = 16
DESIGNS_MAXMIN = 6

#: Axis variants per design in the free-column tasks (signs in planar, angles in position).
VARIANTS = 8

#: Chain orders measured per design (the most compact that respect the link rules), and
#: orders built and checked per design to find them.
ORDERS = 4
SCREENED = 240

#: Chain orders screened per design (all of them while n! is at most this; shared among
#: the design's axis variants).
MAX_PERMUTATIONS = 40_320

#: The (task, joints) cases of the README's table (the docs, the atlas, the benchmark).
COVERED: tuple[tuple[str, int], ...] = (
    ("planar", 3),
    ("planar", 4),
    ("planar-pose", 4),
    ("position", 4),
    ("position", 5),
    ("position", 7),
    ("pose", 7),
    ("pose", 8),
)

#: Efficiency a nominal pose must reach to count as the optimum.
ATTAINED = 0.9999


@dataclass(frozen=True)
class DesignTask:
    """Everything one design of the family search depends on (plain values, picklable).

    Attributes:
        task: ``planar``, ``planar-pose``, ``position`` or ``pose``.
        n: Number of joints.
        failures: Joints locked at once that the design is optimal for (1).
        seed: Seed of the search.
        index: Which design of the seeded sequence.
        reference: The index of efficiency 1: the bound for one failure, the best two-failure
            design's value (:mod:`ftarm.designs.two_failures`) for two.
        orders: Chain orders to keep.
        min_link: Shortest nonzero link piece, as a fraction of the reach.
        clearance: Smallest gap [m] between the bodies of non-neighbouring links at the
            nominal pose (the pose search's default clearance).
        reach: The arm's reach [m] once scaled, or ``None`` when ``length`` sets the scale.
        length: L [m] when it sets the scale (pose tasks), else ``None``.
        directions: Rays of the neighbourhood measure.
        samples: Poses of the workspace median.
    """

    task: str
    n: int
    failures: int
    seed: int
    index: int
    reference: float
    orders: int = ORDERS
    min_link: float = MIN_LINK_FRACTION
    clearance: float = DEFAULT_CLEARANCE
    reach: float | None = 1.0
    length: float | None = None
    directions: int = DIRECTIONS
    samples: int = WORKSPACE_SAMPLES

    def describe(self) -> str:
        """``"pose n = 8, design 3"``: what the chunk covers, for messages."""
        return f"{self.task} n = {self.n}, design {self.index}"


@dataclass(frozen=True)
class Design:
    """A realisable design: joint axes with the tool point at the origin, lengths in L.

    Attributes:
        variants: Axes at the nominal pose, in design order, that all realise the design's
            Jacobian up to column signs (free-column tasks have many: the axis reversed
            through the tool point in ``planar``, the free angle of each axis in
            ``position``); constrained tasks have one.
        index: The exact fault-tolerance index (``min_f sigma_m / sigma_1``).
        exact: Whether it meets the optimality equations (efficiency 1).
        residual: Residual of the optimality equations (0 for free-column tasks).
    """

    variants: tuple[AxisLines, ...]
    index: float
    exact: bool
    residual: float


@dataclass(frozen=True)
class Candidate:
    """One realisation: a design in one chain order, measured.

    Attributes:
        design: Index of the design in the seeded sequence.
        variant: Which of the design's axis variants.
        order: The design's columns in chain order (root to tip).
        chain: The chain, lengths in units of L.
        index: Index at the nominal pose.
        exact: Whether the design meets the optimality equations.
        residual: Their residual.
        violations: The link rules it breaks (empty: sensible).
        radius: Neighbourhood radius [rad] with efficiency at least :data:`LEVEL`.
        workspace_median: Median worst case over the workspace (unitless).
    """

    design: int
    variant: int
    order: tuple[int, ...]
    chain: Chain
    index: float
    exact: bool
    residual: float
    violations: tuple[str, ...]
    radius: float
    workspace_median: float

    @property
    def compactness(self) -> float:
        """Reach over L (the skeleton's length in units of L)."""
        return self.chain.reach


# -- designs -------------------------------------------------------------------------------------


def check_request(task: str, n: int, failures: int = 1) -> int:
    """Validate a synthesis request; return the task dimension m.

    Raises:
        InvalidInputError: for an unsupported task, too few joints or a bad failure count.
    """
    if task not in SYNTHESIS_TASKS:
        raise InvalidInputError(
            f"ftarm synthesises arms for the tasks {', '.join(SYNTHESIS_TASKS)}; got {task!r}: "
            f"{suggest(task, SYNTHESIS_TASKS)}"
        )
    m = SYNTHESIS_TASKS[task]
    if not is_count(n, m + 1):
        raise InvalidInputError(
            f"a fault-tolerant arm for the {task} task (m = {m}) needs more than {m} joints, "
            f"got {n!r}; give at least {m + 1}"
        )
    if failures not in (1, 2) or n - failures < m:
        raise InvalidInputError(
            f"failures must be 1 or 2 with at least m = {m} joints left, got {failures} of {n}"
        )
    return m


def _design_rng(task: DesignTask) -> np.random.Generator:
    return np.random.default_rng([task.seed, task.index, task.n, SYNTHESIS_TASKS[task.task]])


def make_design(task: DesignTask) -> Design:
    """The ``task.index``-th realisable design of the seeded sequence (pure)."""
    m = SYNTHESIS_TASKS[task.task]
    n = task.n
    rng = _design_rng(task)
    if task.task in ("planar", "position"):
        if task.failures == 1:
            columns = givens_design(m, n, seed=int(rng.integers(2**31))).jacobian
        elif task.index == 0:  # the best two-failure design itself, then other searches
            columns = two_failure_design(m, n, seed=task.seed).jacobian
        else:
            columns = search_two_failures(m, n, starts=1, seed=int(rng.integers(2**31)))[0]
        columns = columns * math.sqrt(n / m)
        if task.task == "planar":
            variants = [
                planar_lines(columns, rng.choice([-1.0, 1.0], size=n)) for _ in range(VARIANTS)
            ]
        else:
            variants = [
                position_lines(columns, rng.uniform(0.0, 2 * math.pi, size=n))
                for _ in range(VARIANTS)
            ]
        return Design(tuple(variants), _index(columns, task.failures), True, 0.0)
    param = Parametrisation(task.task, n)
    sigma2 = forced_sigma2(task.task, n)
    assert sigma2 is not None
    if task.failures != 1:
        # No equations to solve: maximise the realisable two-failure index, from a
        # single-failure optimum (even designs; it often leads to the best) or at random.
        x0 = param.random(rng)
        if task.index % 2 == 0:
            x0 = solve_optimal(param, x0, sigma2)[0]
        x, value = best_realisable(param, x0, task.failures)
        return Design((param.lines(x),), value, value >= ATTAINED * task.reference, 0.0)
    tried = []
    for _ in range(ATTEMPTS):
        if task.task == "pose":
            residual, frames = pose_equations_minimum(n, rng)
            x = pose_parameters(frames)
        else:
            x, residual = solve_optimal(param, param.random(rng), sigma2)
        if residual < EXACT_RESIDUAL:
            J = param.jacobian(x)
            return Design((param.lines(x),), _index(J, task.failures), True, residual)
        tried.append((residual, x))
    residual, x = min(tried, key=lambda item: item[0])
    x, value = best_realisable(param, x, task.failures)
    return Design((param.lines(x),), value, False, residual)


def _index(J: NDArray[np.float64], failures: int) -> float:
    return float(fault_tolerance(J, failures).index)


# -- chain orders ----------------------------------------------------------------------------------


def _pair_tables(
    lines: AxisLines,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64]]:
    """Common-normal lengths and feet between every pair of axes, and feet of the tool."""
    n = lines.n
    P, Z = lines.points, lines.directions
    dist = np.zeros((n, n))
    foot = np.full((n, n), np.nan)  # foot[i, j]: parameter on axis i of the normal to axis j
    coincide = np.zeros((n, n), dtype=bool)
    for i, j in itertools.permutations(range(n), 2):
        feet = closest_points(P[i], Z[i], P[j], Z[j])
        if feet is None:
            w = P[j] - P[i]
            dist[i, j] = float(np.linalg.norm(w - (w @ Z[i]) * Z[i]))
            coincide[i, j] = dist[i, j] <= ZERO_LENGTH
        else:
            foot[i, j] = feet[0]
            dist[i, j] = float(np.linalg.norm(P[i] + feet[0] * Z[i] - P[j] - feet[1] * Z[j]))
    tool_foot = np.sum((lines.tool[None, :] - P) * Z, axis=1)
    return dist, foot, coincide, tool_foot


@functools.lru_cache(maxsize=16)
def _all_permutations(n: int) -> NDArray[np.intp]:
    out = np.array(list(itertools.permutations(range(n))), dtype=np.intp)
    out.setflags(write=False)
    return out


def _permutations(n: int, count: int, rng: np.random.Generator) -> NDArray[np.intp]:
    if math.factorial(n) <= count:
        return _all_permutations(n)
    return np.array([rng.permutation(n) for _ in range(count)], dtype=np.intp)


def compact_orders(
    lines: AxisLines,
    min_link: float,
    count: int,
    rng: np.random.Generator,
    permutations: int = MAX_PERMUTATIONS,
) -> list[tuple[float, float, tuple[int, ...]]]:
    """The ``count`` chain orders with the shortest skeleton among those that respect the link
    rules (or, if too few do, the ones that break them least), as ``(shortfall, reach,
    order)``: the total length missing from pieces shorter than ``min_link`` (0 when the rules
    hold) and the skeleton's length in units of L. Screened from pair tables; the caller
    rebuilds each chain exactly."""
    n = lines.n
    dist, foot, coincide, tool_foot = _pair_tables(lines)
    perms = _permutations(n, permutations, rng)
    a = dist[perms[:, :-1], perms[:, 1:]]  # (P, n - 1)
    nxt = np.where(
        np.arange(1, n)[None, :] < n - 1,
        foot[perms[:, 1:], np.roll(perms, -1, axis=1)[:, 1:]],
        tool_foot[perms[:, 1:]],
    )
    prev = foot[perms[:, 1:], perms[:, :-1]]
    d = np.nan_to_num(np.abs(nxt - prev), nan=0.0)
    tool = lines.distances()[perms[:, -1]]
    segments = np.concatenate([np.stack([a, d], axis=2).reshape(len(perms), -1), tool[:, None]], 1)
    reach = segments.sum(axis=1)
    short = (segments > ZERO_LENGTH * reach[:, None]) & (segments < min_link * reach[:, None])
    shortfall = np.sum(np.where(short, min_link * reach[:, None] - segments, 0.0), axis=1)
    shortfall += np.any(coincide[perms[:, :-1], perms[:, 1:]], axis=1) * reach
    key = np.lexsort((reach, shortfall))[:count]
    return [(float(shortfall[k]), float(reach[k]), tuple(int(j) for j in perms[k])) for k in key]


def link_violations(chain: Chain, min_link: float) -> tuple[str, ...]:
    """The link rules ``chain`` breaks, in words (empty when it is sensible).

    Args:
        chain: The chain.
        min_link: Shortest nonzero piece, as a fraction of the reach.
    """
    reach = chain.reach
    names = []
    for i, row in enumerate(chain.dh[1:], start=1):
        names += [(f"a_{i}", abs(row.a)), (f"d_{i + 1}", abs(row.d))]
    names.append((f"a_{chain.n} (tool)", abs(chain.tool_offset)))
    out = [
        f"{name} = {value / reach:.3g} of the reach is shorter than {min_link:g}"
        for name, value in names
        if ZERO_LENGTH * reach < value < min_link * reach
    ]
    out += [f"axes {i} and {i + 1} coincide" for i in chain.coincident_pairs()]
    return tuple(out)


# -- measures around the nominal pose --------------------------------------------------------------


def unit_directions(n: int, count: int) -> NDArray[np.float64]:
    """``count`` fixed unit directions in joint space (scrambled Sobol, Gaussian, seed 0)."""
    from scipy.stats import norm, qmc

    u = qmc.Sobol(d=n, scramble=True, seed=0).random(count)
    g = norm.ppf(np.clip(u, 1e-12, 1 - 1e-12))
    return g / np.linalg.norm(g, axis=1)[:, None]


def workspace_poses(n: int, count: int) -> NDArray[np.float64]:
    """``count`` Sobol poses in ``[-pi, pi]^n`` (seed 0), the synthesised arms' limits."""
    import warnings

    from scipy.stats import qmc

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        u = qmc.Sobol(d=n, scramble=True, seed=0).random(count)
    return math.pi * (2.0 * u - 1.0)


@dataclass(frozen=True)
class BatchMeasures:
    r"""The worst case and the index of a batch of Jacobians (unitless).

    Attributes:
        worst_case: Smallest locked :math:`\sigma_m` over the subsets, shape ``(B,)``.
        index: ``worst_case / sigma_1``, shape ``(B,)``.
    """

    worst_case: NDArray[np.float64]
    index: NDArray[np.float64]


def batch_measures(J: NDArray[np.float64], failures: int) -> BatchMeasures:
    r"""Worst case and index of Jacobians ``(B, m, n)``.

    One failure: the compiled kernel of :func:`ftarm.fault_tolerance`. Several: locking the
    subset s leaves :math:`J_s J_s^T = JJ^T - \sum_{f \in s} j_f j_f^T`, so
    :math:`{}^s\sigma_m^2` is its smallest eigenvalue: one small symmetric eigenvalue problem
    per subset, batched in NumPy (no threads to wake). Squaring costs relative accuracy only
    near a singularity, far below the efficiency levels the synthesis compares;
    ``tests/synthesis/test_synthesis.py`` checks it against :func:`ftarm.fault_tolerance`.
    """
    if failures == 1:  # the compiled kernel (docs/theory.md, section 3)
        ft = fault_tolerance(J, 1, method="compiled", directions=False)
        return BatchMeasures(ft.worst_case, ft.index)
    n = J.shape[2]
    gram = J @ J.transpose(0, 2, 1)
    outer = J.transpose(0, 2, 1)[:, :, :, None] * J.transpose(0, 2, 1)[:, :, None, :]
    subsets = np.array(list(itertools.combinations(range(n), failures)), dtype=np.intp)
    locked = gram[:, None] - outer[:, subsets].sum(axis=2)  # (B, S, m, m)
    low = np.linalg.eigvalsh(locked)[..., 0]
    worst = np.sqrt(np.maximum(low.min(axis=1), 0.0))
    top = np.sqrt(np.maximum(np.linalg.eigvalsh(gram)[:, -1], 0.0))
    index = np.where(top > 0, worst / np.where(top > 0, top, 1.0), 0.0)
    return BatchMeasures(worst, index)


def _indices(chain: Chain, rows: list[int], failures: int, Q: NDArray[np.float64]) -> BatchMeasures:
    return batch_measures(chain.spatial_jacobians(Q)[:, rows], failures)


def neighbourhood_radius(
    chain: Chain,
    task: str,
    failures: int,
    reference: float,
    directions: NDArray[np.float64],
    *,
    level: float = LEVEL,
    step: float = RADIUS_STEP,
    largest: float = RADIUS_MAX,
) -> float:
    """Smallest distance [rad] from q = 0 along ``directions`` at which ``index / reference``
    first drops below ``level`` (``largest`` when it never does within it).

    The rays are walked together in blocks of :data:`RADIUS_BLOCK` grid steps, and the walk
    stops at the first block where any ray crosses; that step is then refined on a grid of
    :data:`RADIUS_BLOCK` points, so the result is within ``step / RADIUS_BLOCK``.

    Args:
        chain: The chain (nominal pose q = 0).
        task: The task.
        failures: Joints locked at once.
        reference: The index of efficiency 1.
        directions: Unit directions ``(K, n)``.
        level: Efficiency threshold.
        step: Grid step [rad].
        largest: Largest radius searched [rad].
    """
    rows = task_rows(task)
    K, n = directions.shape

    def efficiency(t: NDArray[Any]) -> NDArray[np.float64]:
        Q = (t[None, :, None] * directions[:, None, :]).reshape(-1, n)
        return _indices(chain, rows, failures, Q).index.reshape(K, t.size) / reference

    grid = np.arange(1, round(largest / step) + 1) * step
    for start in range(0, grid.size, RADIUS_BLOCK):
        t = grid[start : start + RADIUS_BLOCK]
        below = np.any(efficiency(t) < level, axis=0)
        if below.any():
            hi = float(t[int(np.argmax(below))])
            fine = hi - step + np.arange(1, RADIUS_BLOCK + 1) * (step / RADIUS_BLOCK)
            below = np.any(efficiency(fine) < level, axis=0)
            return float(fine[int(np.argmax(below))] - step / RADIUS_BLOCK)
    return float(largest)


def workspace_median(chain: Chain, task: str, failures: int, samples: int) -> float:
    """Median worst case over ``samples`` Sobol poses in ``[-pi, pi]^n`` (unitless, L = 1)."""
    ft = _indices(chain, task_rows(task), failures, workspace_poses(chain.n, samples))
    return float(np.median(ft.worst_case))


# -- the family search -----------------------------------------------------------------------------


@functools.lru_cache(maxsize=32)
def reference_index(task: str, n: int, failures: int, seed: int = 0) -> float:
    """The index of efficiency 1: the bound ``sqrt((n - m)/n)`` for one failure; for two,
    the value of the best two-failure design :func:`ftarm.designs.two_failures.two_failure_design`
    finds (the bound there is not always attainable, even by free columns)."""
    m = SYNTHESIS_TASKS[task]
    if failures == 1:
        return ideal_worst_case(m, n, 1)
    return two_failure_design(m, n, seed=seed).value


def evaluate_design(task: DesignTask) -> list[Candidate]:
    """Build design ``task.index``, keep its most compact sensible chain orders and measure
    each (neighbourhood and workspace). A pure function of ``task``.

    Up to :data:`SCREENED` orders (shared among the axis variants; those that meet the link
    rules by the pair tables first, then the most compact, every variant's best before any
    second best) are built, each arm shape once, and checked against the link rules and for
    the bodies' clearance, which is cheap; the first ``task.orders`` that pass (or, if too few
    do, those that break the fewest rules) are measured.
    """
    design = make_design(task)
    rng = _design_rng(task)
    per_variant = [
        compact_orders(
            lines,
            task.min_link,
            max(1, SCREENED // len(design.variants)),
            rng,
            MAX_PERMUTATIONS // len(design.variants),
        )
        for lines in design.variants
    ]
    ranked = sorted(
        (shortfall > 0, rank, shortfall, reach, v, order)
        for v, orders in enumerate(per_variant)
        for rank, (shortfall, reach, order) in enumerate(orders)
    )
    built: list[tuple[int, tuple[int, ...], Chain, tuple[str, ...]]] = []
    shapes: set[tuple[float, ...]] = set()
    for breaks_rules, _, _, _, v, order in ranked:
        sensible = sum(1 for b in built if not b[3])
        if sensible == task.orders or (breaks_rules and len(built) >= task.orders):
            break
        try:
            chain = chain_from_lines(design.variants[v].permuted(np.array(order)))
        except ValueError:
            continue  # coincident consecutive axes
        shape = _shape(chain)
        if shape in shapes:  # the same arm as one already built
            continue
        shapes.add(shape)
        built.append((v, order, chain, _violations(chain, task)))
    built.sort(key=lambda b: len(b[3]))  # stable: the sensible ones first, compact first
    directions = unit_directions(task.n, task.directions)
    return [
        Candidate(
            design=task.index,
            variant=v,
            order=order,
            chain=chain,
            index=design.index,
            exact=design.exact,
            residual=design.residual,
            violations=violations,
            radius=neighbourhood_radius(
                chain, task.task, task.failures, task.reference, directions
            ),
            workspace_median=workspace_median(chain, task.task, task.failures, task.samples),
        )
        for v, order, chain, violations in built[: task.orders]
    ]


def _shape(chain: Chain) -> tuple[float, ...]:
    """The chain's DH table, rounded relative to its reach: equal for the same arm."""
    rows = [(r.a / chain.reach, r.alpha, r.d / chain.reach, r.theta) for r in chain.dh]
    values = np.round(np.append(np.ravel(rows), chain.tool_offset / chain.reach), 6)
    return tuple((values + 0.0).tolist())


def _violations(chain: Chain, task: DesignTask) -> tuple[str, ...]:
    """The link rules, and the bodies' clearance at the nominal pose once scaled to metres."""
    violations = link_violations(chain, task.min_link)
    metres = task.reach / chain.reach if task.reach is not None else float(task.length or 1.0)
    gap, pair = self_clearance(chain, 1.0)  # in units of L
    if gap * metres < task.clearance:
        violations += (
            f"links {pair[0]} and {pair[1]} are {1e3 * gap * metres:.1f} mm apart at the nominal "
            f"pose, less than {1e3 * task.clearance:g} mm",
        )
    return violations


def design_chunk(_: None, task: DesignTask) -> list[Candidate]:
    """:func:`evaluate_design` in the form an executor runs (``func(shared, task)``)."""
    return evaluate_design(task)


def choose(candidates: list[Candidate]) -> Candidate:
    """The preferred candidate: sensible links first, then the best index (within 1e-9),
    then the largest neighbourhood (ties within :data:`RADIUS_TIE`), then the workspace
    median."""
    if not candidates:
        raise InvalidInputError("no candidate arm could be built; try another --seed")
    pool = [c for c in candidates if not c.violations] or candidates
    top = max(c.index for c in pool)
    pool = [c for c in pool if c.index >= top - 1e-9]
    widest = max(c.radius for c in pool)
    pool = [c for c in pool if c.radius >= (1 - RADIUS_TIE) * widest]
    return max(pool, key=lambda c: (c.workspace_median, c.radius))


@dataclass(frozen=True)
class SynthesizedArm:
    """A synthesised arm at its nominal pose (q = 0), scaled to its reach.

    Attributes:
        task: The task space.
        m: Task dimension.
        n: Number of joints.
        failures: Joints locked at once the design is optimal for.
        seed: Seed of the family search.
        length: Characteristic length L [m] (part of the design in the pose tasks).
        reach: Length of the kinematic skeleton [m] (:attr:`ftarm.synthesis.dh.Chain.reach`).
        min_link: Shortest nonzero link piece [m].
        chain: The chain in metres (modified DH).
        lines: The joint axes at the nominal pose [m], in the base frame.
        jacobian: The task Jacobian at the nominal pose (unitless, linear rows over L).
        measures: Its fault-tolerance measures.
        reference: The index of efficiency 1 (the bound for one failure, the best
            two-failure design's value for two).
        efficiency: ``index / reference`` at the nominal pose.
        attainable: Whether revolute joints can reach efficiency 1 here (see ``evidence``).
        evidence: Why the optimum is, or is not, attained.
        neighbourhood_radius: Radius [rad] around the nominal pose with efficiency >= LEVEL.
        workspace_median: Median worst case over the workspace (unitless).
        violations: Link rules broken (empty: every rule met).
        scale: The design's own unit of length [m]: the distance of every axis from the tool
            point in ``planar``, ``position`` and ``pose`` (over sqrt 2 in ``planar-pose``);
            it is L unless ``length`` set another unit; the bodies are sized by it.
        clearance: Smallest gap between the bodies of non-neighbouring links at the nominal
            pose [m] (:func:`ftarm.synthesis.shape.self_clearance`; negative: they overlap).
        candidates: Realisations measured.
        sensible: Realisations that met every link rule.
        seconds: Wall-clock time [s].
    """

    task: str
    m: int
    n: int
    failures: int
    seed: int
    length: float
    reach: float
    min_link: float
    chain: Chain
    lines: AxisLines
    jacobian: NDArray[np.float64]
    measures: FaultTolerance
    reference: float
    efficiency: float
    attainable: bool
    evidence: str
    neighbourhood_radius: float
    workspace_median: float
    violations: tuple[str, ...]
    scale: float
    clearance: float
    candidates: int
    sensible: int
    seconds: float
    joint_names: tuple[str, ...] = field(default=())

    @property
    def nominal(self) -> NDArray[np.float64]:
        """The nominal pose, q = 0 [rad]."""
        return np.zeros(self.n)

    def dh_table(self) -> list[dict[str, float]]:
        """The modified DH rows (``a`` = a_{i-1} [m], ``alpha`` [rad], ``d`` [m], ``theta``)."""
        return [row.to_dict() for row in self.chain.dh]

    @property
    def command(self) -> str:
        """The ``ftarm synthesize`` command that builds this arm (with ``--out DIR``)."""
        return (
            f"ftarm synthesize --task {self.task} --joints {self.n} --failures {self.failures} "
            f"--seed {self.seed} --out DIR"
        )

    def summary(self) -> dict[str, Any]:
        """The short JSON form ``ftarm compare --synthesize`` prints beside a real arm."""
        return {
            "task": self.task,
            "n": self.n,
            "failures": self.failures,
            "efficiency": self.efficiency,
            "index": float(self.measures.index),
            "attainable": self.attainable,
            "evidence": self.evidence,
            "length": self.length,
            "reach": self.reach,
            "neighbourhood_radius": self.neighbourhood_radius,
            "workspace_median": self.workspace_median,
            "dh": self.dh_table(),
            "command": self.command,
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON form (see ``docs/cli.md``)."""
        return {
            "task": self.task,
            "m": self.m,
            "n": self.n,
            "failures": self.failures,
            "seed": self.seed,
            "length": self.length,
            "reach": self.reach,
            "min_link": self.min_link,
            "convention": "modified DH (Craig): T = Rx(alpha) Tx(a) Rz(theta + q) Tz(d)",
            "dh": self.dh_table(),
            "tool_offset": self.chain.tool_offset,
            "axes": {
                "points": self.lines.points.tolist(),
                "directions": self.lines.directions.tolist(),
                "tool": self.lines.tool.tolist(),
            },
            "nominal": self.nominal.tolist(),
            "jacobian": self.jacobian.tolist(),
            "reference": self.reference,
            "efficiency": self.efficiency,
            "attainable": self.attainable,
            "evidence": self.evidence,
            "neighbourhood_radius": self.neighbourhood_radius,
            "neighbourhood_level": LEVEL,
            "workspace_median": self.workspace_median,
            "violations": list(self.violations),
            "clearance": None if math.isinf(self.clearance) else self.clearance,
            "candidates": self.candidates,
            "sensible": self.sensible,
            "seconds": self.seconds,
            **self.measures.to_dict(),
        }


def _evidence(
    task: str, n: int, failures: int, reference: float, candidates: list[Candidate]
) -> tuple[bool, str]:
    exact = [c for c in candidates if c.exact]
    if failures != 1:
        best = max(c.index for c in candidates)
        if exact:
            return True, (
                f"the best two-failure design ({reference:.6f}) is realised (index {best:.6f})"
            )
        return False, (
            f"revolute joints reach a two-failure index of {best:.6f} from "
            f"{len({c.design for c in candidates})} starts, below the best design's "
            f"{reference:.6f}; the best realisable design is reported"
        )
    if exact:
        least = min(c.residual for c in exact)
        return True, f"the optimality equations are met (residual {least:.1e})"
    designs = {c.design: c.residual for c in candidates}
    return False, (
        f"the optimality equations for revolute joints have no solution from {len(designs)} "
        f"starts (least residual {min(designs.values()):.3g}); the best index over realisable "
        "designs is reported instead (docs/theory.md, section 5)"
    )


def synthesize(
    task: str,
    n: int,
    *,
    failures: int = 1,
    seed: int = 0,
    reach: float | None = None,
    length: float | None = None,
    min_link: float | None = None,
    designs: int | None = None,
    orders: int = ORDERS,
    executor: Executor | None = None,
) -> SynthesizedArm:
    """Synthesise a serial revolute arm whose nominal pose is optimally fault tolerant.

    Args:
        task: ``planar``, ``planar-pose``, ``position`` or ``pose``.
        n: Number of joints, more than the task dimension.
        failures: Joints locked at once the design is optimal for: 1, or 2 (the target is
            then the best two-failure design of :mod:`ftarm.designs.two_failures`).
        seed: Seed of the family search (the result is a pure function of the arguments).
        reach: Length of the kinematic skeleton [m] (default 1 m, or from ``length``).
        length: Characteristic length L [m]. In the pose tasks L is part of the design (the
            axes sit at a fixed distance from the tool in units of L), so it sets the scale
            and cannot be combined with ``reach``; in ``planar`` and ``position`` it is only
            the unit of the linear rows (default: the axes' distance from the tool point).
        min_link: Shortest nonzero link piece [m] (default 5 % of the reach).
        designs: Designs to try (default 16, or 6 where each needs a max-min search).
        orders: Chain orders kept per design.
        executor: Where the designs are evaluated (:mod:`ftarm.executor`; default this
            process). Each design is one chunk, a pure function of its
            :class:`DesignTask`; the candidates are merged in design order.

    Returns:
        The :class:`SynthesizedArm`.

    Raises:
        InvalidInputError: for an unsupported task, too few joints, or a bad reach, length
            or minimum link.
    """
    start = time.perf_counter()
    m = check_request(task, n, failures)
    scale_free = task in ("planar", "position")
    _check_lengths(task, reach, length, min_link, scale_free)
    designs = _design_count(task, n, failures, designs)
    reach_m, fraction = _units(reach, length, min_link, scale_free)
    reference = reference_index(task, n, failures, seed)
    tasks = [
        DesignTask(
            task,
            n,
            failures,
            seed,
            j,
            reference,
            orders=orders,
            min_link=fraction,
            reach=reach_m,
            length=None if reach_m is not None else length,
        )
        for j in range(designs)
    ]
    candidates = _run_designs(tasks, executor)
    best = choose(candidates)
    attainable, evidence = _evidence(task, n, failures, reference, candidates)
    factor, L = _scale(best.chain, reach_m, length, scale_free)
    chain = best.chain.scaled(factor)
    lines = _base_lines(chain)
    J = _nominal_jacobian(chain, task, L)
    ft = fault_tolerance(J, failures)
    return SynthesizedArm(
        task=task,
        m=m,
        n=n,
        failures=failures,
        seed=seed,
        length=float(L),
        reach=chain.reach,
        min_link=fraction * chain.reach,
        chain=chain,
        lines=lines,
        jacobian=J,
        measures=ft,
        reference=reference,
        efficiency=float(ft.index) / reference,
        attainable=attainable,
        evidence=evidence,
        neighbourhood_radius=best.radius,
        workspace_median=best.workspace_median * (factor / L if scale_free else 1.0),
        violations=best.violations,
        scale=factor,
        clearance=self_clearance(chain, factor)[0],
        candidates=len(candidates),
        sensible=sum(1 for c in candidates if not c.violations),
        seconds=time.perf_counter() - start,
        joint_names=tuple(f"joint{i + 1}" for i in range(n)),
    )


#: Smallest and largest reach, L and shortest link piece of a synthesised arm [m].
LENGTH_RANGE = (1e-6, 1e6)


def _check_lengths(
    task: str,
    reach: float | None,
    length: float | None,
    min_link: float | None,
    scale_free: bool,
) -> None:
    """Check the lengths given to :func:`synthesize` [m].

    Raises:
        InvalidInputError: for a length that is not a positive number, or both the reach
            and L in a pose task (where L sets the arm's size).
    """
    for label, value in (("reach", reach), ("length", length), ("min_link", min_link)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise InvalidInputError(f"the {label} must be a positive number of metres, got {value}")
        if value is not None and not LENGTH_RANGE[0] <= value <= LENGTH_RANGE[1]:
            raise InvalidInputError(
                f"the {label} {value:g} m is outside {LENGTH_RANGE[0]:g} to {LENGTH_RANGE[1]:g} m, "
                "the sizes ftarm builds arms of (their links and inertias would not be finite)"
            )
    if not scale_free and reach is not None and length is not None:
        raise InvalidInputError(
            f"in the {task} task L is part of the design and sets the arm's size: give the "
            "reach or the length, not both"
        )


def _design_count(task: str, n: int, failures: int, designs: int | None) -> int:
    """The number of designs to try: ``designs``, or the default for the task.

    Raises:
        InvalidInputError: for a number that is not a positive integer.
    """
    if designs is None:
        designs = DESIGNS_EXACT if _exact_possible(task, n, failures) else DESIGNS_MAXMIN
    if not is_count(designs, 1):
        raise InvalidInputError(f"designs must be a positive integer, got {designs!r}")
    return designs


def _units(
    reach: float | None, length: float | None, min_link: float | None, scale_free: bool
) -> tuple[float | None, float]:
    """The reach the designs are scaled to [m] (``None``: a pose task's given L sets the
    scale), and the shortest link piece as a fraction of it (unitless)."""
    reach_m = 1.0 if reach is None and (scale_free or length is None) else reach
    fraction = MIN_LINK_FRACTION if min_link is None or reach_m is None else min_link / reach_m
    return reach_m, fraction


def _run_designs(tasks: list[DesignTask], executor: Executor | None) -> list[Candidate]:
    """Evaluate the designs on the executor; their candidates, merged in design order."""
    groups: dict[int, list[Candidate]] = {}
    resolve(executor).run(
        design_chunk, None, tasks, groups.__setitem__, describe=DesignTask.describe
    )
    return [c for i in range(len(tasks)) for c in groups[i]]


def _scale(
    unit_chain: Chain, reach_m: float | None, length: float | None, scale_free: bool
) -> tuple[float, float]:
    """The factor [m] that scales the chosen design to its size, and L [m].

    Args:
        unit_chain: The chosen design's chain, in its own unit.
        reach_m: The reach it is scaled to [m], or ``None`` (a pose task with a given L).
        length: The given L [m], or ``None``.
        scale_free: Whether the task is ``planar`` or ``position`` (L only sets units).
    """
    if reach_m is None:  # pose tasks with a given L: the design's unit is L
        assert length is not None
        factor = length
    else:
        factor = reach_m / unit_chain.reach
    L = factor if not scale_free or length is None else length
    return factor, L


def synthesize_like(arm: Any, *, seed: int = 0) -> SynthesizedArm:
    """A synthesised arm with the task and number of joints of ``arm`` (a real arm's peer).

    Raises:
        InvalidInputError: when the arm's task is not one ftarm synthesises for, or the arm
            is not redundant for it.
    """
    check_like(arm)
    return synthesize(arm.task.name, arm.n, seed=seed)


def check_like(arm: Any) -> None:
    """Check, before any work, that :func:`synthesize_like` can build a peer of ``arm``.

    Raises:
        InvalidInputError: as :func:`synthesize_like`.
    """
    if arm.task.name not in SYNTHESIS_TASKS:
        raise InvalidInputError(
            f"arms are synthesised for the tasks {', '.join(SYNTHESIS_TASKS)}; {arm.name} is "
            f"measured in the task {arm.task.name!r}: choose one of those with --task"
        )
    check_request(arm.task.name, arm.n)


def _exact_possible(task: str, n: int, failures: int) -> bool:
    """Whether designs here come from exact equations (cheap) rather than max-min searches."""
    if failures != 1:
        return False
    return not (task == "pose" and n < 8)


def _base_lines(chain: Chain) -> AxisLines:
    frames = chain.frames()
    tool = (frames[-1] @ chain.tool)[:3, 3]
    return AxisLines(frames[:, :3, 3].copy(), frames[:, :3, 2].copy(), tool)


def _nominal_jacobian(chain: Chain, task: str, length: float) -> NDArray[np.float64]:
    J6 = chain.spatial_jacobians(np.zeros((1, chain.n)))[0]
    J6[:3] /= length
    return J6[task_rows(task)]
