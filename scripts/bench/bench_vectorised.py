"""Whether LLVM vectorised the single-failure kernel's lane loops across poses.

Run: python scripts/bench/bench_vectorised.py

Compiles the kernel's steps ``_sweeps_kernel`` (the Jacobi sweeps, ``_jacobi_lanes`` inlined),
``_qr_kernel`` (the QR, ``_householder_lanes`` inlined), ``_roots_kernel`` (shares and secular
solves) and ``_finish_kernel`` (directions and report) of ``ftarm/_kernels/svd.py`` in an empty
temporary ``NUMBA_CACHE_DIR`` (numba shows no machine code for a cached function) for the
kernel's arrays (6-D task, 7 joints, ``_LANES`` poses), and counts in their machine code the
packed (vector, ``ymm``: four doubles) and scalar divisions, square roots and multiply-adds.
Vectorised lane loops show packed divisions and roots (the Jacobi rotation, the Newton steps,
the directions) and packed multiply-adds; the scalar ones left are the loops' remainders (a
lane count not a multiple of the vector width), the row-by-row path for other row counts and
the per-pose reporting. On a CPU without AVX2 there is
no ``ymm`` code at all. This is a check to run by hand, not a test: the instructions depend on
the CPU and the LLVM version.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile

PATTERNS = {
    "packed div/sqrt": r"\bv(?:div|sqrt)pd\s+[^\n]*%ymm",
    "scalar div/sqrt": r"\bv(?:div|sqrt)sd\b",
    "packed fma": r"\bvfn?m(?:add|sub)\d+pd\s+[^\n]*%ymm",
    "scalar fma": r"\bvfn?m(?:add|sub)\d+sd\b",
}


def counts(asm: str) -> dict[str, int]:
    """How often each instruction kind of :data:`PATTERNS` occurs in ``asm``."""
    return {name: len(re.findall(pattern, asm)) for name, pattern in PATTERNS.items()}


def main() -> int:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["NUMBA_CACHE_DIR"] = tmp  # before numba is imported
        import numpy as np

        from ftarm._kernels import svd

        m, n, lanes = 6, 7, svd._LANES
        svd.single_failure_batch(np.zeros((lanes, m, n)), 1e-12)  # every step, its real types
        vectorised = True
        for func in (svd._sweeps_kernel, svd._qr_kernel, svd._roots_kernel, svd._finish_kernel):
            for asm in func.inspect_asm().values():
                found = counts(asm)
                print(f"{func.__name__:<20} " + ", ".join(f"{k} {v}" for k, v in found.items()))
                vectorised &= found["packed fma"] > 0
                if func is not svd._qr_kernel:
                    vectorised &= found["packed div/sqrt"] > 0
    print("lane loops vectorised" if vectorised else "lane loops NOT vectorised (scalar code)")
    return 0 if vectorised else 1


if __name__ == "__main__":
    sys.exit(main())
