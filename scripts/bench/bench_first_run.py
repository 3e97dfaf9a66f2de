"""What a new user waits for: the first batch command after an install against the second.

Run: python scripts/bench/bench_first_run.py [--command "optimize panda"] [--kernels]

Both runs are fresh processes sharing one empty temporary ``NUMBA_CACHE_DIR`` (what a fresh
venv right after ``pip install .`` has: no compiled kernel on disk), so the first compiles the
kernels the command uses and the second loads them. The bar: the first run at most 10 s more
than the second. ``--kernels`` also times compiling each batch kernel alone, each in a fresh
process with its own empty cache (the seconds ``ftarm._kernels.KERNELS`` quotes), and all of
them with and without the helper process of ``ftarm._kernels.warm_up``.
"""

from __future__ import annotations

import argparse
import os
import resource
import shlex
import subprocess
import sys
import tempfile
import time


def load_average() -> str:
    one, five, fifteen = os.getloadavg()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"load average {one:.1f} / {five:.1f} / {fifteen:.1f} on {cores} cores"


def children_cpu() -> float:
    """CPU time [s] (user and system) of the finished child processes so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed_run(argv: list[str], env: dict[str, str]) -> tuple[float, str, float]:
    """Wall time [s] of one fresh process, what it wrote to stderr, and its CPU time [s]
    with its own children's (the helper process): on a loaded machine the CPU time says more."""
    t0 = time.perf_counter()
    c0 = children_cpu()
    out = subprocess.run(argv, capture_output=True, text=True, env=env, check=True)
    return time.perf_counter() - t0, out.stderr, children_cpu() - c0


def kernel_times() -> None:
    """Compile each kernel alone, then all of them with and without the helper process."""
    from ftarm._kernels import KERNELS

    print("\ncompiling in a fresh process with an empty cache (numba's import included):")
    runs = [(name, f"k._compile({name!r})") for name in KERNELS]
    runs.append(("all, with the helper process", "k.warm_up()"))
    runs.append(("all, in this process only", "k.warm_up(helper=False)"))
    for label, call in runs:
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            code = f"import ftarm._kernels as k; {call}"
            seconds, _, cpu = timed_run([sys.executable, "-c", code], env)
        print(f"  {label:<36} {seconds:>7.1f} s  CPU {cpu:>6.1f} s  ({load_average()})")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--command", default="optimize panda", help="The ftarm command.")
    parser.add_argument("--kernels", action="store_true", help="Also time each kernel.")
    args = parser.parse_args()
    argv = [sys.executable, "-m", "ftarm", *shlex.split(args.command)]
    print(f"ftarm {args.command}: first and second run, one empty numba cache")
    print(f"  {load_average()} (before)")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        first, notes, first_cpu = timed_run(argv, env)
        second, _, second_cpu = timed_run(argv, env)
    for line in notes.splitlines():
        if "compil" in line:
            print(f"  stderr of the first run: {line}")
    print(f"  first run  {first:>7.1f} s  CPU {first_cpu:>6.1f} s (with the helper process)")
    print(f"  second run {second:>7.1f} s  CPU {second_cpu:>6.1f} s")
    extra = first - second
    print(f"  the first waits {extra:.1f} s more; bar <= 10 s: {'PASS' if extra <= 10 else 'FAIL'}")
    print(f"  {load_average()} (after)")
    if args.kernels:
        kernel_times()
    return 0 if extra <= 10 else 1


if __name__ == "__main__":
    sys.exit(main())
