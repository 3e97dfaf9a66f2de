r"""Fault-tolerance measures of a Jacobian: what dexterity is left when joints lock.

Notation follows Maciejewski, *Fault Tolerant Properties of Kinematically Redundant
Manipulators* (1990). For an ``m x n`` Jacobian :math:`J` and a locked joint :math:`f`,
:math:`{}^fJ` is :math:`J` without column :math:`f`; its :math:`m`-th singular value
:math:`{}^f\sigma_m` is the dexterity left in the worst task direction, and the minimum over
:math:`f` is the worst-case fault tolerance of the pose.

Everything here works on plain arrays of shape ``(..., m, n)`` and knows nothing of robots.
Units follow the Jacobian's: if its rows are unitless (see :mod:`ftarm.arm.tasks`) so are the
singular values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm._kernels import Method, use_compiled
from ftarm._threads import sized
from ftarm.checks import is_count, is_integer
from ftarm.defaults import DEFAULT_MAX_SUBSETS
from ftarm.exceptions import InvalidInputError, TooManySubsetsError

_EPS = float(np.finfo(float).eps)

#: Singular values at most ``ZERO_RTOL * sigma_1`` are reported as exactly 0: a locked
#: ``f_sigma_m`` below it is a failure that leaves the task singular, and a healthy ``sigma_m``
#: below it makes J rank deficient (``locked_share`` and ``relative_manipulability`` are then
#: 0, not ratios of rounding noise). It is about 4500 ulps, far above the rounding of a
#: Jacobian and its SVD (a few times ``max(m, n) * eps``) and far below any dexterity that
#: moves a tip (1e-12 of sigma_1 is a picometre per radian on a 1 m arm).
ZERO_RTOL = 1e-12


def ideal_worst_case(m: int, n: int, failures: int = 1) -> float:
    r"""Best worst-case fault tolerance an arm with unit largest singular value can reach.

    For one locked joint this is :math:`\sqrt{(n-m)/n}`, the corrected eq. (25) of the seed
    paper (it prints :math:`\sqrt{(n-m)/m}`, which its own examples contradict). It is an upper
    bound on :attr:`FaultTolerance.index` and on the smallest relative manipulability for any
    Jacobian (proof in ``docs/theory.md``), reached by the Givens designs.

    For ``failures = k > 1`` the value returned, :math:`\sqrt{(n'-m)/n'}` with
    :math:`n' = n - k + 1`, is still a proven upper bound (lock any ``k - 1`` joints, then apply
    the single-failure bound to the arm that is left) but it is not always attainable.

    Args:
        m: Task-space dimension, ``m >= 1``.
        n: Number of joints, ``n >= 1``.
        failures: Number of joints locked at once, ``k >= 1``.

    Returns:
        The bound, unitless, in ``[0, 1)``; 0 when ``n - k + 1 <= m``.

    Raises:
        InvalidInputError: if ``m``, ``n`` or ``failures`` is not a positive integer.
    """
    for label, value in (("m", m), ("n", n), ("failures", failures)):
        if not is_count(value, 1):
            raise InvalidInputError(f"{label} must be a positive integer, got {value!r}")
    n_left = n - failures + 1
    if n_left <= m:
        return 0.0
    return math.sqrt((n_left - m) / n_left)


@dataclass(frozen=True)
class FaultTolerance:
    r"""Fault-tolerance measures of one Jacobian or a batch of them.

    Arrays have the batch shape ``...`` of the input in front. ``S`` is the number of locked
    subsets: ``n`` for single failures (subset ``f`` is joint ``f``), ``C(n, k)`` otherwise.

    Attributes:
        m: Task-space dimension (rows of J).
        n: Number of joints (columns of J).
        failures: Number of joints locked at once, ``k``.
        subsets: The locked subsets, in the order of the per-subset arrays.
        sigma: Singular values of J, largest first, shape ``(..., m)`` (zero-padded when
            ``n < m``), in the Jacobian's units; values at most :data:`ZERO_RTOL` times
            ``sigma_1`` are exactly 0.
        locked_sigma_min: :math:`{}^f\sigma_m` for each subset, shape ``(..., S)``: the m-th
            singular value of J with the subset's columns removed; exactly 0 when fewer than m
            columns are left or it is at most :data:`ZERO_RTOL` times ``sigma_1``.
        worst_direction: For each subset, the unit task-space direction that loses most
            (the output singular vector of :math:`{}^f\sigma_m`), shape ``(..., S, m)``. Its
            sign makes it point along the locked joint's own column where that is defined.
            ``None`` when measured with ``directions=False`` (not computed).
        worst_case: Minimum of ``locked_sigma_min`` over subsets, shape ``(...)``.
        critical_subset: The joints of the minimising subset, shape ``(..., k)``.
        range_share: :math:`R_i` (eq. 7), diagonal of the projector onto the row space of J,
            shape ``(..., n)``. It equals the paper's :math:`\|j_i\|^2` when :math:`JJ^T = I`.
        null_share: :math:`N_i = 1 - R_i` (eqs. 8-9), computed from the null-space rows of V
            so that it stays accurate when it is tiny, shape ``(..., n)``. Both shares lie in
            ``[0, 1]``.
        relative_manipulability: For each joint,
            :math:`\sqrt{\det({}^fJ\,{}^fJ^T)/\det(JJ^T)} = \sqrt{N_f}` (Roberts and
            Maciejewski), shape ``(..., n)``; 0 where J itself is rank deficient, and values
            at most :data:`ZERO_RTOL` are 0.
        index: ``worst_case / sigma_1``, scale-free, shape ``(...)`` (0 when J = 0).
        ideal: :func:`ideal_worst_case` for ``(m, n, failures)``.
        efficiency: ``index / ideal``, shape ``(...)``; 0 when ``ideal`` is 0.
    """

    m: int
    n: int
    failures: int
    subsets: tuple[tuple[int, ...], ...]
    sigma: NDArray[np.float64]
    locked_sigma_min: NDArray[np.float64]
    worst_direction: NDArray[np.float64] | None
    worst_case: NDArray[np.float64]
    critical_subset: NDArray[np.int64]
    range_share: NDArray[np.float64]
    null_share: NDArray[np.float64]
    relative_manipulability: NDArray[np.float64]
    index: NDArray[np.float64]
    ideal: float
    efficiency: NDArray[np.float64]

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Leading batch shape of the input (``()`` for a single Jacobian)."""
        return tuple(self.worst_case.shape)

    @property
    def critical_joint(self) -> NDArray[np.int64]:
        """Index of the critical joint, shape ``(...)`` (single failures only).

        Raises:
            InvalidInputError: when ``failures > 1``; use :attr:`critical_subset` then.
        """
        if self.failures != 1:
            raise InvalidInputError(
                "critical_joint is defined for single failures; use critical_subset"
            )
        return np.asarray(self.critical_subset[..., 0])

    @property
    def directions(self) -> NDArray[np.float64]:
        """:attr:`worst_direction`, which these measures must hold.

        Raises:
            InvalidInputError: when they were measured with ``directions=False``.
        """
        if self.worst_direction is None:
            raise InvalidInputError(
                "these measures hold no worst directions (measured with directions=False); "
                "measure with fault_tolerance(J) to have them"
            )
        return self.worst_direction

    @property
    def locked_share(self) -> NDArray[np.float64]:
        r"""Share of the healthy :math:`\sigma_m` left after each failure, shape ``(..., S)``.

        ``locked_sigma_min / sigma_m``; it lies in ``[0, 1]`` by interlacing, and is 0 where
        the healthy arm is already singular. Rounding can put the ratio a few ulps above 1
        (a locked zero column leaves the singular values as they were), so it is clipped.
        """
        sm = self.sigma[..., -1:]
        safe = np.where(sm > 0, sm, 1.0)
        return np.clip(np.where(sm > 0, self.locked_sigma_min / safe, 0.0), 0.0, 1.0)

    def to_dict(self, joint_names: Sequence[str] | None = None) -> dict[str, Any]:
        """Return the JSON-ready dictionary of the measures (lists, strings and numbers).

        The keys are the JSON contract shared by every ``ftarm ... --json`` command:
        ``m``, ``n``, ``failures``, ``sigma``, ``locked_sigma_min``, ``locked_share``,
        ``worst_direction``, ``worst_case``, ``critical_joint``, ``critical_index``, ``index``,
        ``ideal``, ``efficiency``, ``range_share``, ``null_share``,
        ``relative_manipulability`` and, for ``failures > 1``, ``subsets``.

        ``critical_joint`` is always the critical joint's name (the names of a critical subset
        joined by ``+``); ``critical_index`` is its column (a list of columns for a subset).

        Args:
            joint_names: The names of the columns (default: ``"1"`` to ``"n"``, 1-based, for a
                Jacobian without an arm).
        """
        names = [str(j + 1) for j in range(self.n)] if joint_names is None else list(joint_names)
        labels = np.array(["+".join(names[j] for j in s) for s in self.subsets], dtype=object)
        critical = labels[np.argmin(self.locked_sigma_min, axis=-1)]
        index: Any = (
            self.critical_subset[..., 0].tolist()
            if self.failures == 1
            else self.critical_subset.tolist()
        )
        out: dict[str, Any] = {
            "m": self.m,
            "n": self.n,
            "failures": self.failures,
            "sigma": self.sigma.tolist(),
            "locked_sigma_min": self.locked_sigma_min.tolist(),
            "locked_share": self.locked_share.tolist(),
            "worst_direction": None
            if self.worst_direction is None
            else self.worst_direction.tolist(),
            "worst_case": self.worst_case.tolist(),
            "critical_joint": critical.tolist() if isinstance(critical, np.ndarray) else critical,
            "critical_index": index,
            "index": self.index.tolist(),
            "ideal": self.ideal,
            "efficiency": self.efficiency.tolist(),
            "range_share": self.range_share.tolist(),
            "null_share": self.null_share.tolist(),
            "relative_manipulability": self.relative_manipulability.tolist(),
        }
        if self.failures != 1:
            out["subsets"] = [list(s) for s in self.subsets]
        return out


def _times_power_of_two(x: NDArray[np.float64], exponent: NDArray[np.int64]) -> NDArray[np.float64]:
    """``x * 2**exponent`` per leading index, exactly (``exponent`` has ``x``'s first axis).

    A product with a power of two is exact (rounded as ``np.ldexp`` rounds, for results in the
    denormal range), and a multiplication is eight times faster than ``np.ldexp``; exponents
    whose power of two is not a normal float take ``np.ldexp``.
    """
    shape = (-1,) + (1,) * (x.ndim - 1)
    if exponent.size == 0 or np.max(np.abs(exponent)) <= 1000:
        return x * np.ldexp(1.0, exponent).reshape(shape)
    return np.ldexp(x, exponent.reshape(shape))


def _as_jacobian(jacobian: ArrayLike) -> NDArray[np.float64]:
    try:
        raw = np.asarray(jacobian)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"the Jacobian must be a numeric array: {exc}") from None
    if raw.dtype.kind == "c":  # NumPy would drop the imaginary parts with a warning
        raise InvalidInputError(
            "the Jacobian is complex; ftarm measures real Jacobians: pass its real part "
            "(np.real) if the imaginary parts are rounding noise"
        )
    if raw.dtype.kind in "USV":
        raise InvalidInputError(f"the Jacobian must be a numeric array, got {raw.dtype} values")
    try:
        J = np.asarray(jacobian, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"the Jacobian must be a numeric array: {exc}") from None
    if J.ndim < 2 or J.shape[-1] < 1 or J.shape[-2] < 1:
        raise InvalidInputError(
            f"the Jacobian must have shape (..., m, n) with m, n >= 1, got {J.shape}"
        )
    if not np.all(np.isfinite(J)):
        raise InvalidInputError("the Jacobian contains NaN or inf; check the pose it came from")
    return J


#: Batches smaller than this run the compiled kernel on one thread: waking the thread pool
#: costs more than the work (0.05 ms for one 6 x 7 pose; 0.5 to 15 ms with two threads on a
#: loaded machine), and the pose search measures one pose at a time.
_PARALLEL_MIN = 64


def _orient(u: NDArray[np.float64], cols: NDArray[np.float64]) -> NDArray[np.float64]:
    """Fix the sign of unit vectors ``u`` (..., m): along ``cols`` (..., m) where defined."""
    dot = np.sum(u * cols, axis=-1)
    scale = np.maximum(np.linalg.norm(cols, axis=-1), 1.0)
    big = np.take_along_axis(u, np.argmax(np.abs(u), axis=-1)[..., None], axis=-1)[..., 0]
    sign = np.where(np.abs(dot) > 1e-9 * scale, np.sign(dot), np.sign(big))
    sign = np.where(sign == 0, 1.0, sign)
    return u * sign[..., None]


def locked_svd(
    J: NDArray[np.float64], subsets: tuple[tuple[int, ...], ...], tol: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Direct evaluation: one SVD of J with each subset's columns removed.

    Args:
        J: Jacobians, shape (B, m, n).
        subsets: Locked subsets of equal size k.
        tol: Rank tolerance per Jacobian, shape (B,).

    Returns:
        ``(locked_sigma_min (B, S), worst_direction (B, S, m))``.
    """
    B, m, n = J.shape
    k = len(subsets[0])
    keep = np.array([[j for j in range(n) if j not in s] for s in subsets], dtype=np.intp)
    S = len(subsets)
    values = np.zeros((B, S))
    dirs = np.zeros((B, S, m))
    chunk = max(1, 2_000_000 // max(1, S * m * max(1, n - k)))
    for start in range(0, B, chunk):
        stop = min(B, start + chunk)
        fJ = J[start:stop][:, :, keep].transpose(0, 2, 1, 3)  # (b, S, m, n-k)
        U, s, _ = np.linalg.svd(fJ, full_matrices=True)
        if n - k >= m:
            values[start:stop] = s[..., m - 1]
        dirs[start:stop] = U[..., :, m - 1]
    values = np.where(values > tol[:, None], values, 0.0)
    return values, dirs


def _shares_svd(
    J: NDArray[np.float64],
) -> tuple[NDArray[np.float64], ...]:
    """sigma (zero-padded to m), range and null shares, rank tolerance and full-rank flags."""
    B, m, n = J.shape
    _, s, Vt = np.linalg.svd(J, full_matrices=True)
    sigma = np.zeros((B, m))
    sigma[:, : s.shape[1]] = s
    tol = ZERO_RTOL * sigma[:, 0]
    rank = np.sum(s > tol[:, None], axis=1)
    in_range = np.arange(n)[None, :, None] < rank[:, None, None]  # rows of Vt
    V2 = Vt**2
    range_share = np.sum(np.where(in_range, V2, 0.0), axis=1)
    null_share = np.sum(np.where(in_range, 0.0, V2), axis=1)
    return sigma, range_share, null_share, tol, rank == m


def _compiled_measures(J: NDArray[np.float64], directions: bool) -> tuple[Any, ...]:
    """The measures of a batch ``(B, m, n)``, ``n > m``, by the compiled kernel (the worst
    directions ``None`` unless ``directions``).

    The kernel scales each Jacobian by a power of two itself (exact: the measures of ``s J``
    are ``s`` times those of J, from denormals to 1e308), reports values at most
    :data:`ZERO_RTOL` sigma_1 as 0 and finds the worst case, so nothing else passes over the
    batch; only Jacobians rank deficient at :data:`ZERO_RTOL` (not at the kernel's rank
    tolerance) take their shares from one SVD here.
    """
    from ftarm._kernels.svd import single_failure_batch

    with sized(J.shape[0], _PARALLEL_MIN):
        out = single_failure_batch(J, ZERO_RTOL, directions)
    sigma, values, dirs, range_share, null_share, relative, worst, crit, index, expo, redo = out
    if np.any(redo):
        Jr = _times_power_of_two(J[redo], -expo[redo])
        _, rs, ns, _, _ = _shares_svd(Jr)
        range_share[redo] = np.clip(rs, 0.0, 1.0)
        null_share[redo] = np.clip(ns, 0.0, 1.0)
    if expo.size and np.max(expo) > 1000:  # only then can a scaled-back value overflow
        _refuse_overflow(sigma, values)
    dirs = dirs if directions else None
    return sigma, values, dirs, range_share, null_share, relative, worst, crit, index


#: Entries of the stacked Jacobians per call of the compiled kernel in
#: :func:`_compiled_pair_measures` (each pose is ``n - 1`` Jacobians of ``m x (n - 1)``
#: there): 16 MB of them, and as much again of directions.
_PAIR_ENTRIES = 2_000_000


def _compiled_pair_measures(
    J: NDArray[np.float64], subsets: tuple[tuple[int, ...], ...], directions: bool
) -> tuple[Any, ...]:
    """The measures of a batch ``(B, m, n)``, ``n >= m + 2``, for two joints locked at once, by
    the compiled single-failure kernel: joints ``f`` and ``g > f`` locked leave ``fJ`` (J
    without column ``f``) with its column of joint ``g`` locked, so the kernel on every ``fJ``
    (``f < n - 1``) gives every pair's value and worst direction; the singular values and
    shares are J's own, from the kernel on J.

    The kernel reports the values of ``fJ`` at most :data:`ZERO_RTOL` of its own sigma_1 as 0;
    a pair's value is then also 0 at most :data:`ZERO_RTOL` of J's sigma_1 (as in
    :func:`_direct_measures`), and its direction is oriented along the sum of the two locked
    columns (:func:`_orient`, on J scaled as there).
    """
    from ftarm._kernels.svd import single_failure_batch

    B, m, n = J.shape
    sigma, _, _, range_share, null_share, relative, _, _, _ = _compiled_measures(J, False)
    first = np.array([s[0] for s in subsets], dtype=np.intp)
    column = np.array([s[1] - 1 for s in subsets], dtype=np.intp)  # g's column in fJ
    keep = np.array([[j for j in range(n) if j != f] for f in range(n - 1)], dtype=np.intp)
    values = np.empty((B, len(subsets)))
    dirs = np.empty((B, len(subsets), m)) if directions else None
    chunk = max(1, _PAIR_ENTRIES // ((n - 1) * m * (n - 1)))
    for start in range(0, B, chunk):
        stop = min(B, start + chunk)
        fJ = np.ascontiguousarray(J[start:stop][:, :, keep].transpose(0, 2, 1, 3))
        with sized(fJ.shape[0] * fJ.shape[1], _PARALLEL_MIN):
            out = single_failure_batch(fJ.reshape(-1, m, n - 1), ZERO_RTOL, directions)
        locked = out[1].reshape(stop - start, n - 1, n - 1)
        values[start:stop] = locked[:, first, column]
        if dirs is not None:
            dirs[start:stop] = out[2].reshape(stop - start, n - 1, n - 1, m)[:, first, column]
    _refuse_overflow(sigma, values)
    tol = ZERO_RTOL * sigma[:, 0]
    values = np.where(values > tol[:, None], values, 0.0)
    if dirs is not None:
        exponent = np.frexp(np.max(np.abs(J), axis=(1, 2)))[1].astype(np.int64)
        Jb = _times_power_of_two(J, -exponent)
        cols = np.stack([Jb[:, :, list(sub)].sum(axis=2) for sub in subsets], axis=1)
        dirs = _orient(dirs, cols)
    crit = np.argmin(values, axis=1)
    worst = values[np.arange(B), crit]
    s1 = sigma[:, 0]
    index = np.where(s1 > 0, worst / np.where(s1 > 0, s1, 1.0), 0.0)
    return sigma, values, dirs, range_share, null_share, relative, worst, crit, index


def _refuse_overflow(sigma: NDArray[np.float64], values: NDArray[np.float64]) -> None:
    if not (np.all(np.isfinite(sigma)) and np.all(np.isfinite(values))):
        raise InvalidInputError(
            "the Jacobian's singular values overflow floating point (entries near 1e308); "
            "scale it down (change its units)"
        )


def _direct_measures(
    Jraw: NDArray[np.float64], subsets: tuple[tuple[int, ...], ...]
) -> tuple[NDArray[Any], ...]:
    """The measures of a batch ``(B, m, n)`` by one SVD per locked subset (NumPy).

    Each Jacobian is scaled by a power of two (exact) so that its largest entry is in
    [0.5, 1): the measures are then the same for ``s J`` and J up to the factor ``s``, and
    no square in the SVDs overflows or underflows.
    """
    B = Jraw.shape[0]
    peak = np.max(np.abs(Jraw), axis=(1, 2))
    exponent = np.frexp(peak)[1].astype(np.int64)  # 0 for a zero Jacobian
    Jb = np.ascontiguousarray(_times_power_of_two(Jraw, -exponent))
    sigma, range_share, null_share, tol, full_rank = _shares_svd(Jb)
    values, dirs = locked_svd(Jb, subsets, tol)
    cols = np.stack([Jb[:, :, list(sub)].sum(axis=2) for sub in subsets], axis=1)
    dirs = _orient(dirs, cols)
    sigma = np.where(sigma > tol[:, None], sigma, 0.0)
    # Shares are squared norms of rows of an orthogonal matrix: in [0, 1] up to rounding.
    range_share = np.clip(range_share, 0.0, 1.0)
    null_share = np.clip(null_share, 0.0, 1.0)
    relative = np.where(full_rank[:, None], np.sqrt(null_share), 0.0)
    relative = np.where(relative > ZERO_RTOL, relative, 0.0)
    crit = np.argmin(values, axis=1)
    worst = values[np.arange(B), crit]
    s1 = sigma[:, 0]
    index = np.where(s1 > 0, worst / np.where(s1 > 0, s1, 1.0), 0.0)
    with np.errstate(over="ignore"):  # an overflow is refused just below
        sigma = _times_power_of_two(sigma, exponent)
        values = _times_power_of_two(values, exponent)
        worst = _times_power_of_two(worst, exponent)
    _refuse_overflow(sigma, values)
    return sigma, values, dirs, range_share, null_share, relative, worst, crit, index


def locked_subsets(
    m: int, n: int, failures: int, max_subsets: int = DEFAULT_MAX_SUBSETS
) -> tuple[tuple[int, ...], ...]:
    """The subsets of ``failures`` joints that lock at once, of an ``m x n`` Jacobian, in the
    order of every per-subset array (joint ``f`` alone for single failures).

    Raises:
        InvalidInputError: for ``failures`` that is not an integer in ``1 .. n - 1``.
        TooManySubsetsError: when ``C(n, failures) > max_subsets``.
    """
    if not is_integer(failures):
        raise InvalidInputError(f"failures must be an integer, got {failures!r}")
    if not 1 <= failures < n:
        raise InvalidInputError(
            f"failures must be between 1 and n - 1 = {n - 1} for a {m} x {n} Jacobian, "
            f"got {failures}"
        )
    count = math.comb(n, failures)
    if count > max_subsets:
        raise TooManySubsetsError(
            f"locking {failures} of {n} joints means {count} subsets per pose, over the limit "
            f"of {max_subsets}; raise `max_subsets` or lock fewer joints",
            parameter="max_subsets",
        )
    return tuple(combinations(range(n), failures))


def fault_tolerance(
    jacobian: ArrayLike,
    failures: int = 1,
    *,
    max_subsets: int = DEFAULT_MAX_SUBSETS,
    method: Method = "auto",
    directions: bool = True,
) -> FaultTolerance:
    r"""Measure how much dexterity is left when joints lock, for one Jacobian or a batch.

    Single failures use one QR and one Jacobi SVD of J per pose and solve, for every joint at
    once, the secular equation of the rank-one downdate :math:`{}^fJ\,{}^fJ^T = JJ^T - j_f j_f^T`
    (compiled, :mod:`ftarm._kernels.svd`). Two failures in a batch run the same kernel on J
    without each joint ``f`` (its locked columns are the pairs ``(f, g)``, ``g > f``) when that
    is still redundant (``n >= m + 2``); single poses, small batches and three or more failures
    take one SVD per locked subset. The two agree to rounding (``tests/kernels/test_kernels.py``,
    ``tests/measures/test_locked.py``).

    Args:
        jacobian: Jacobian(s), shape ``(..., m, n)``, finite.
        failures: Number of joints locked at once, ``1 <= k < n``.
        max_subsets: Refuse to evaluate more than this many subsets ``C(n, k)`` per pose.
        method: ``"auto"``, ``"compiled"`` or ``"direct"`` for single failures (see
            :data:`ftarm._kernels.Method`) and two with ``n >= m + 2``; more are always
            direct.
        directions: Also find each subset's worst direction (``worst_direction``; ``None``
            without). A batch measured without them takes less time, and its first compiled
            run compiles one kernel less; every other measure is the same to the bit.

    Returns:
        The :class:`FaultTolerance` measures.

    Raises:
        InvalidInputError: for a badly shaped or non-finite Jacobian, or a bad ``failures``.
        TooManySubsetsError: when ``C(n, k) > max_subsets``.

    Example:
        >>> import numpy as np, ftarm
        >>> J = np.array([[np.sqrt(2/3), -np.sqrt(1/6), -np.sqrt(1/6)],
        ...               [0.0, np.sqrt(1/2), -np.sqrt(1/2)]])
        >>> round(float(ftarm.fault_tolerance(J).worst_case), 12)  # eq. (18): sqrt(1/3)
        0.57735026919
    """
    J = _as_jacobian(jacobian)
    *batch, m, n = J.shape
    subsets = locked_subsets(m, n, failures, max_subsets)
    k = failures

    Jraw = J.reshape(-1, m, n)
    B = Jraw.shape[0]
    try:
        compiled = use_compiled(method, B)
    except ValueError as exc:
        raise InvalidInputError(str(exc)) from None
    if k == 1 and n > m and compiled:
        measures = _compiled_measures(np.ascontiguousarray(Jraw), directions)
    elif k == 2 and n >= m + 2 and compiled:
        measures = _compiled_pair_measures(np.ascontiguousarray(Jraw), subsets, directions)
    else:
        measures = _direct_measures(Jraw, subsets)
    sigma, values, dirs, range_share, null_share, relative, worst, crit, index = measures
    critical_subset = np.asarray(subsets, dtype=np.int64)[crit]
    ideal = ideal_worst_case(m, n, k)
    efficiency = index / ideal if ideal > 0 else np.zeros_like(index)

    shape = tuple(batch)
    return FaultTolerance(
        m=m,
        n=n,
        failures=k,
        subsets=subsets,
        sigma=sigma.reshape(*shape, m),
        locked_sigma_min=values.reshape(*shape, len(subsets)),
        worst_direction=dirs.reshape(*shape, len(subsets), m) if directions else None,
        worst_case=worst.reshape(shape),
        critical_subset=critical_subset.reshape(*shape, k),
        range_share=range_share.reshape(*shape, n),
        null_share=null_share.reshape(*shape, n),
        relative_manipulability=relative.reshape(*shape, n),
        index=index.reshape(shape),
        ideal=ideal,
        efficiency=np.asarray(efficiency).reshape(shape),
    )
