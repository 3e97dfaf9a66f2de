"""The seed paper's Section IV reproduced, and its errata checked numerically.

Every matrix here is the corrected form (see ``docs/paper.md``); :func:`errata` recomputes,
for each printed equation that is wrong, the numbers that show it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.designs.givens import givens_design, rotation_angle
from ftarm.measures.locked import fault_tolerance, ideal_worst_case

_R = math.sqrt

#: Tolerance of the reproduction checks (absolute, unitless).
CHECK_TOL = 1e-12

#: Values of the family parameter alpha [rad] used for eq. (22).
ALPHAS = (0.0, math.pi / 6, math.pi / 4, math.pi / 3, 1.0, 2.5)


def eq16_vt() -> NDArray[np.float64]:
    """V^T of the planar 3-joint example: eq. (16) on top of the null vector of eq. (17)."""
    return np.array(
        [
            [_R(2 / 3), -_R(1 / 6), -_R(1 / 6)],
            [0.0, _R(1 / 2), -_R(1 / 2)],
            [_R(1 / 3), _R(1 / 3), _R(1 / 3)],
        ]
    )


def eq20_vt(*, printed: bool = False) -> NDArray[np.float64]:
    """V^T of the planar 4-joint example, eq. (20).

    Args:
        printed: Return the matrix as printed (row 3 is minus row 1, so it is not orthogonal)
            instead of the corrected one.
    """
    s = _R(1 / 2)
    row3 = [-s, 0.0, -s, 0.0] if printed else [-s, 0.0, s, 0.0]
    return np.array([[s, 0.0, s, 0.0], [0.0, s, 0.0, s], row3, [0.0, s, 0.0, -s]])


def eq22_vt(alpha: float, *, printed: bool = False) -> NDArray[np.float64]:
    """V^T of the family of planar 4-joint optimal configurations, eq. (22).

    Args:
        alpha: The family parameter [rad].
        printed: Return the matrix as printed (the sine terms lack the factor sqrt(1/2), so
            rows are not unit for alpha != 0) instead of the corrected one.
    """
    s = _R(1 / 2)
    c, sn = math.cos(alpha), math.sin(alpha)
    k = 1.0 if printed else s
    return np.array(
        [
            [s, 0.0, s * c, -k * sn],
            [0.0, s, k * sn, s * c],
            [s, 0.0, -s * c, k * sn],
            [0.0, s, -k * sn, -s * c],
        ]
    )


def eq23_vt() -> NDArray[np.float64]:
    """V^T of the spatial 4-joint positioning example, eq. (23) (printed correctly)."""
    return np.array(
        [
            [-_R(3 / 4), _R(1 / 12), _R(1 / 12), _R(1 / 12)],
            [0.0, -_R(2 / 3), _R(1 / 6), _R(1 / 6)],
            [0.0, 0.0, -_R(1 / 2), _R(1 / 2)],
            [0.5, 0.5, 0.5, 0.5],
        ]
    )


@dataclass(frozen=True)
class Example:
    """One worked example of Section IV and its reproduction.

    Attributes:
        equation: Where it is in the paper, e.g. ``"16-18"``.
        label: What it is.
        m: Task-space dimension.
        n: Number of joints.
        stated: The worst-case dexterity the paper states (unitless).
        computed: ``locked_sigma_min`` for each joint, from the corrected matrix.
        orthogonality_error: ``max |V^T V - I|`` of the corrected matrix.
        ideal: ``ideal_worst_case(m, n)``.
        givens_worst_case: Worst case of a Givens design of the same size.
        extra: Further checks (null space, directions) and whether they hold.
    """

    equation: str
    label: str
    m: int
    n: int
    stated: float
    computed: tuple[float, ...]
    orthogonality_error: float
    ideal: float
    givens_worst_case: float
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Whether every computed value matches the statement and every extra check holds."""
        return (
            all(abs(v - self.stated) <= CHECK_TOL for v in self.computed)
            and self.orthogonality_error <= CHECK_TOL
            and abs(self.ideal - self.stated) <= CHECK_TOL
            and all(bool(v) for k, v in self.extra.items() if k.endswith("_ok"))
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (``equation``, ``m``, ``n``, ``stated``, ``computed``, ``ok``, ...)."""
        return {
            "equation": self.equation,
            "label": self.label,
            "m": self.m,
            "n": self.n,
            "stated": self.stated,
            "computed": list(self.computed),
            "orthogonality_error": self.orthogonality_error,
            "ideal": self.ideal,
            "givens_worst_case": self.givens_worst_case,
            "ok": self.ok,
            **self.extra,
        }


def _example(
    equation: str, label: str, vt: NDArray[np.float64], m: int, stated: float, **extra: Any
) -> Example:
    n = vt.shape[0]
    ft = fault_tolerance(vt[:m])
    design = givens_design(m, n, seed=0)
    return Example(
        equation=equation,
        label=label,
        m=m,
        n=n,
        stated=stated,
        computed=tuple(float(v) for v in ft.locked_sigma_min),
        orthogonality_error=float(np.max(np.abs(vt @ vt.T - np.eye(n)))),
        ideal=ideal_worst_case(m, n),
        givens_worst_case=float(fault_tolerance(design.jacobian).worst_case),
        extra=extra,
    )


def examples() -> list[Example]:
    """Reproduce every example of Section IV from the corrected matrices.

    Returns:
        Eqs. (16)-(19), (20)-(21), the family (22) for each of :data:`ALPHAS`, and (23)-(24).
    """
    vt16 = eq16_vt()
    J16 = vt16[:2]
    ft16 = fault_tolerance(J16)
    columns = J16 / np.linalg.norm(J16, axis=0)
    null16 = np.full(3, _R(1 / 3))
    out = [
        _example(
            "16-19",
            "planar 3-joint arm, joints 120 degrees apart",
            vt16,
            2,
            _R(1 / 3),
            null_space_ok=bool(np.allclose(J16 @ null16, 0.0, atol=CHECK_TOL)),
            null_share=ft16.null_share.tolist(),
            eq19_direction_ok=bool(np.allclose(ft16.directions, columns.T, atol=1e-10)),
        ),
        _example(
            "20-21", "planar 4-joint arm, joints in duplicated pairs", eq20_vt(), 2, _R(1 / 2)
        ),
    ]
    for alpha in ALPHAS:
        out.append(
            _example(
                "22",
                f"planar 4-joint family, alpha = {alpha:.4f} rad",
                eq22_vt(alpha),
                2,
                _R(1 / 2),
                alpha=alpha,
            )
        )
    out.append(_example("23-24", "spatial 4-joint positioning arm", eq23_vt(), 3, 0.5))
    return out


def _eq13_residuals(seed: int = 0) -> tuple[float, float]:
    """Norm mismatch left by the printed and by the corrected root of eq. (13)."""
    rng = np.random.default_rng(seed)
    ji, jk = rng.standard_normal(3), rng.standard_normal(3)
    a, b, p = float(ji @ ji), float(jk @ jk), float(ji @ jk)

    def mismatch(theta: float) -> float:
        c, s = math.cos(theta), math.sin(theta)
        return abs(np.sum((c * ji + s * jk) ** 2) - np.sum((c * jk - s * ji) ** 2))

    # Printed: t^2 + (4p/(a-b)) t - 1 = 0; corrected: t^2 - (4p/(a-b)) t - 1 = 0.
    printed_t = np.roots([1.0, 4 * p / (a - b), -1.0])
    corrected_t = np.roots([1.0, -4 * p / (a - b), -1.0])
    printed = min(mismatch(math.atan(t)) for t in printed_t.real)
    corrected = max(mismatch(math.atan(t)) for t in corrected_t.real)
    closed = mismatch(rotation_angle(a, b, p))
    return printed, max(corrected, closed)


#: Sweeps of the eq. (14) check, and its sizes.
EQ14_SWEEPS = 30
_EQ14_SIZE = (2, 4)


def eq14_rotations(n: int, *, printed: bool = False) -> list[tuple[int, int, int]]:
    """The plane rotations of one sweep of eq. (14), as ``(i, k, power)`` (0-based columns).

    Args:
        n: Number of joints.
        printed: Read the product as printed, ``prod_i prod_{k=i+1}^n Q_ij``: its factor does
            not depend on ``k``, so (with ``j`` the first index the inner product takes,
            ``i + 1``) each inner product is one rotation of the pair ``(i, i+1)`` raised to the
            power ``n - i``. Corrected: every pair ``(i, k)`` once, ``Q_ik``.
    """
    if printed:
        return [(i, i + 1, n - 1 - i) for i in range(n - 1)]
    return [(i, k, 1) for i in range(n - 1) for k in range(i + 1, n)]


def _sweep_spread(
    vt: NDArray[np.float64], m: int, rotations: list[tuple[int, int, int]], sweeps: int
) -> float:
    """``max R_i - min R_i`` after ``sweeps`` sweeps of the given rotations (eqs. 11-13)."""
    X = np.array(vt, dtype=float).T  # rows of X are the columns of V^T
    for _ in range(sweeps):
        for i, k, power in rotations:
            a, b = float(X[i, :m] @ X[i, :m]), float(X[k, :m] @ X[k, :m])
            p = float(X[i, :m] @ X[k, :m])
            theta = power * rotation_angle(a, b, p)
            c, s = math.cos(theta), math.sin(theta)
            xi = X[i].copy()
            X[i] = c * xi + s * X[k]
            X[k] = c * X[k] - s * xi
    shares = np.sum(X[:, :m] ** 2, axis=1)
    return float(shares.max() - shares.min())


def eq14_spreads(seed: int = 0) -> tuple[float, float]:
    """Spread of ``R_i`` left by the sweeps of eq. (14), as printed and as corrected.

    Both start from the same seeded Haar-random ``V^T`` (m = 2, n = 4) and run
    :data:`EQ14_SWEEPS` sweeps; the corrected product balances every column, the printed one
    does not.
    """
    from ftarm.designs.givens import haar_orthogonal

    m, n = _EQ14_SIZE
    start = haar_orthogonal(n, np.random.default_rng(seed))
    printed = _sweep_spread(start, m, eq14_rotations(n, printed=True), EQ14_SWEEPS)
    corrected = _sweep_spread(start, m, eq14_rotations(n), EQ14_SWEEPS)
    return printed, corrected


def errata() -> list[dict[str, Any]]:
    """The printed equations that disagree with the paper's examples or with the algebra.

    Each entry has ``equation``, ``printed``, ``corrected``, ``check`` (what was computed),
    ``printed_value`` and ``corrected_value`` (the numbers of the check) and ``holds``
    (whether the numbers show the printed form wrong and the corrected one right).
    """
    out: list[dict[str, Any]] = []

    printed, corrected = _eq13_residuals()
    out.append(
        {
            "equation": "13",
            "printed": "tan^2(t) + [4 sum j_il j_kl / sum (j_il^2 - j_kl^2)] tan(t) - 1 = 0",
            "corrected": "tan^2(t) - [4 sum j_il j_kl / sum (j_il^2 - j_kl^2)] tan(t) - 1 = 0",
            "check": "| |j_i'|^2 - |j_k'|^2 | after the rotation of eqs. (11)-(12), random columns",
            "printed_value": float(printed),
            "corrected_value": float(corrected),
            "holds": bool(printed > 1e-3 and corrected < CHECK_TOL),
        }
    )
    printed14, corrected14 = eq14_spreads()
    out.append(
        {
            "equation": "14",
            "printed": "Q_l = prod_i prod_{k=i+1}^n Q_ij",
            "corrected": "Q_l = prod_i prod_{k=i+1}^n Q_ik",
            "check": f"spread of R_i after {EQ14_SWEEPS} sweeps, m = 2, n = 4 (printed: the "
            "factor does not depend on k, so each inner product is Q_i,i+1 to the power n - i)",
            "printed_value": printed14,
            "corrected_value": corrected14,
            "holds": bool(printed14 > 1e-3 and corrected14 < CHECK_TOL),
        }
    )
    bad20, good20 = eq20_vt(printed=True), eq20_vt()
    printed20 = float(np.max(np.abs(bad20 @ bad20.T - np.eye(4))))
    corrected20 = float(np.max(np.abs(good20 @ good20.T - np.eye(4))))
    out.append(
        {
            "equation": "20",
            "printed": "row 3 = [-sqrt(1/2), 0, -sqrt(1/2), 0] (minus row 1)",
            "corrected": "row 3 = [-sqrt(1/2), 0, sqrt(1/2), 0]",
            "check": "max |V^T V - I|",
            "printed_value": printed20,
            "corrected_value": corrected20,
            "holds": printed20 > 0.1 and corrected20 < CHECK_TOL,
        }
    )
    alpha = math.pi / 3
    bad22, good22 = eq22_vt(alpha, printed=True), eq22_vt(alpha)
    printed22 = float(np.max(np.abs(bad22 @ bad22.T - np.eye(4))))
    corrected22 = float(np.max(np.abs(good22 @ good22.T - np.eye(4))))
    out.append(
        {
            "equation": "22",
            "printed": "entries +-s(alpha) without a factor",
            "corrected": "entries +-sqrt(1/2) s(alpha), like the c(alpha) entries",
            "check": f"max |V^T V - I| at alpha = pi/3 (printed rows have norm^2 "
            f"3/2 - c^2/2 = {1.5 - math.cos(alpha) ** 2 / 2:.3f})",
            "printed_value": printed22,
            "corrected_value": corrected22,
            "holds": printed22 > 0.1 and corrected22 < CHECK_TOL,
        }
    )
    stated = {(2, 3): _R(1 / 3), (2, 4): _R(1 / 2), (3, 4): 0.5}
    printed_gap = max(abs(_R((n - m) / m) - v) for (m, n), v in stated.items())
    corrected_gap = max(abs(ideal_worst_case(m, n) - v) for (m, n), v in stated.items())
    out.append(
        {
            "equation": "25",
            "printed": "f_sigma_m <= sqrt((n - m) / m)",
            "corrected": "f_sigma_m <= sigma_1 sqrt((n - m) / n), with equality at the optima",
            "check": "max |bound - stated optimum| over eqs. (18), (21), (24)",
            "printed_value": printed_gap,
            "corrected_value": corrected_gap,
            "holds": printed_gap > 0.1 and corrected_gap < CHECK_TOL,
        }
    )
    spread16 = float(np.ptp(fault_tolerance(eq16_vt()[:2]).locked_sigma_min))
    out.append(
        {
            "equation": "text of Section II",
            "printed": "all of the f_sigma_m are equal for 1 < f < n",
            "corrected": "for 1 <= f <= n (every joint, the first and last included)",
            "check": "eq. (16): max - min of f_sigma_2 over every f, the first and last included",
            "printed_value": None,
            "corrected_value": spread16,
            "holds": bool(spread16 < CHECK_TOL),
        }
    )
    return out


def bound_table(max_n: int = 8) -> list[dict[str, Any]]:
    """``ideal_worst_case(m, n)`` and a Givens design's worst case for ``1 <= m < n <= max_n``."""
    rows = []
    for n in range(2, max_n + 1):
        for m in range(1, n):
            design = givens_design(m, n, seed=0)
            rows.append(
                {
                    "m": m,
                    "n": n,
                    "ideal": ideal_worst_case(m, n),
                    "givens_worst_case": float(fault_tolerance(design.jacobian).worst_case),
                    "sweeps": design.sweeps,
                }
            )
    return rows
