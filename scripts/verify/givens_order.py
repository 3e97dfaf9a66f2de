"""How the pair order of a Givens sweep changes convergence (cyclic, as eq. 14, vs shuffled).

Run: python scripts/verify/givens_order.py [--sweeps 40]

For each size it prints the spread of the squared column norms (max R_i - min R_i) after
1, 2, 4, ... sweeps, for the paper's row-cyclic order and for ftarm's shuffled order.
"""

from __future__ import annotations

import argparse

from ftarm.designs.givens import givens_design
from ftarm.exceptions import ConvergenceError


def spreads(m: int, n: int, order: str, sweeps: int) -> list[float]:
    """Spread after each sweep (the run stops early when it converges)."""
    try:
        return list(givens_design(m, n, seed=0, order=order, max_sweeps=sweeps).spread)
    except ConvergenceError:
        pass
    out = []
    for s in range(1, sweeps + 1):
        try:
            return list(givens_design(m, n, seed=0, order=order, max_sweeps=s).spread)
        except ConvergenceError as exc:
            out.append(float(str(exc).split("norms is ")[1].split(" ")[0]))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweeps", type=int, default=40)
    args = parser.parse_args()
    marks = [s for s in (1, 2, 4, 8, 16, 32, 40, 64) if s <= args.sweeps]
    print("spread of R_i after k sweeps (seed 0); '-' = converged before")
    print(f"{'m':>3} {'n':>3} {'order':>9} " + " ".join(f"{'k=' + str(k):>9}" for k in marks))
    for m, n in [(2, 3), (3, 7), (6, 20), (6, 60)]:
        for order in ("cyclic", "shuffled"):
            sp = spreads(m, n, order, args.sweeps)
            cells = [f"{sp[k - 1]:9.1e}" if k <= len(sp) else f"{'-':>9}" for k in marks]
            print(f"{m:>3} {n:>3} {order:>9} " + " ".join(cells))


if __name__ == "__main__":
    main()
