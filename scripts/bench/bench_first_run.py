"""What a new user waits for: the first batch command after an install against the second.

Run: python scripts/bench/bench_first_run.py [--command "optimize panda"] [--kernels]
[--against PATH] [--rounds N] [--no-commands]

Both runs are fresh processes sharing one empty temporary ``NUMBA_CACHE_DIR`` (what a fresh
venv right after ``pip install .`` has: no compiled kernel on disk) and one empty temporary
working folder (for a command's ``--out``), so the first compiles the kernels the command uses
and the second loads them. The bar: the first run at most 10 s more than the second.
``--against PATH`` runs the same with ``PYTHONPATH=PATH`` (another checkout, e.g. a worktree
of main), alternating with this one for ``--rounds`` rounds, so that both see the same load.
``--kernels`` also times compiling each kernel alone, each in a fresh process with its own
empty cache, all of them with and without the helper processes of ``ftarm._kernels.warm_up``,
and each one after the other in one process (the CPU seconds ``ftarm._kernels.KERNELS`` quotes:
after the first, none pays numba's set-up).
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
from pathlib import Path


def load_average() -> str:
    one, five, fifteen = os.getloadavg()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"load average {one:.1f} / {five:.1f} / {fifteen:.1f} on {cores} cores"


def children_cpu() -> float:
    """CPU time [s] (user and system) of the finished child processes so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed_run(
    argv: list[str], env: dict[str, str], cwd: str | None = None
) -> tuple[float, str, float]:
    """Wall time [s] of one fresh process, what it wrote to stderr, and its CPU time [s]
    with its own children's (the helper processes): on a loaded machine the CPU time says more."""
    t0 = time.perf_counter()
    c0 = children_cpu()
    out = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=cwd, check=True)
    return time.perf_counter() - t0, out.stderr, children_cpu() - c0


def kernel_times(path: str) -> None:
    """Compile each kernel alone, then all of them with and without the helper processes."""
    names = subprocess.run(
        [sys.executable, "-c", "import ftarm._kernels as k; print(*k.KERNELS)"],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": path},
        cwd=tempfile.gettempdir(),  # not this checkout's folder, which -c would import first
        check=True,
    ).stdout.split()
    print(f"\ncompiling in a fresh process with an empty cache (numba's import included), {path}:")
    runs = [(name, f"k._compile({name!r})") for name in names]
    runs.append(("all, with the helper processes", "k.warm_up()"))
    runs.append(("all, in this process only", "k.warm_up(helper=False)"))
    for label, call in runs:
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": path}
            code = f"import ftarm._kernels as k; {call}"
            seconds, _, cpu = timed_run([sys.executable, "-c", code], env, cache)
        print(f"  {label:<36} {seconds:>7.1f} s  CPU {cpu:>6.1f} s  ({load_average()})")
    in_order(path)


#: Compiles every kernel in the order of KERNELS in one process and prints each one's CPU
#: time: after the first, none pays numba's set-up (the figures KERNELS quotes).
_IN_ORDER = """
import time
import ftarm._kernels as k
for name in k.KERNELS:
    start = time.process_time()
    k._compile(name)
    print(name, time.process_time() - start)
"""


def in_order(path: str) -> None:
    """Compile every kernel one after the other in one fresh process; print each one's CPU."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": path}
        out = subprocess.run(
            [sys.executable, "-c", _IN_ORDER], capture_output=True, text=True, env=env,
            cwd=cache, check=True,
        ).stdout  # fmt: skip
    print(f"\none after the other in one fresh process, CPU ({load_average()}):")
    for line in out.splitlines():
        name, cpu = line.split()
        print(f"  {name:<36} CPU {float(cpu):>6.1f} s")


def first_and_second(command: str, path: str) -> float:
    """Run ``ftarm COMMAND`` twice on one empty cache with ``PYTHONPATH=path``; print the
    times and return how much longer the first took [s]."""
    argv = [sys.executable, "-m", "ftarm", *shlex.split(command)]
    print(f"ftarm {command}, PYTHONPATH={path}: first and second run, one empty numba cache")
    print(f"  {load_average()} (before)")
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as work:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": path}
        first, notes, first_cpu = timed_run(argv, env, work)
        extra_args = ["--force"] if "--out" in command else []
        second, _, second_cpu = timed_run(argv + extra_args, env, work)
    for line in notes.splitlines():
        if "compil" in line:
            print(f"  stderr of the first run: {line}")
    print(f"  first run  {first:>7.1f} s  CPU {first_cpu:>6.1f} s (with the helper processes)")
    print(f"  second run {second:>7.1f} s  CPU {second_cpu:>6.1f} s")
    extra = first - second
    print(
        f"  the first waits {extra:.1f} s more, CPU {first_cpu - second_cpu:.1f} s more; "
        f"bar <= 10 s: {'PASS' if extra <= 10 else 'FAIL'}"
    )
    print(f"  {load_average()} (after)")
    return extra


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--command", action="append", help="The ftarm command (repeatable; default optimize panda)."
    )
    parser.add_argument("--kernels", action="store_true", help="Also time each kernel.")
    parser.add_argument("--no-commands", action="store_true", help="Only time the kernels.")
    parser.add_argument("--against", help="Another checkout to alternate with (PYTHONPATH).")
    parser.add_argument("--rounds", type=int, default=1, help="Rounds with --against.")
    args = parser.parse_args()
    here = str(Path(__file__).resolve().parents[2])
    paths = [here] if args.against is None else [args.against, here]
    worst = 0.0
    if not args.no_commands:
        for _ in range(args.rounds if args.against else 1):
            for command in args.command or ["optimize panda"]:
                for path in paths:
                    extra = first_and_second(command, path)
                    worst = max(worst, extra) if path == here else worst
    if args.kernels or args.no_commands:
        for path in paths:
            kernel_times(path)
    return 0 if worst <= 10 else 1


if __name__ == "__main__":
    sys.exit(main())
