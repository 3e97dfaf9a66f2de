"""Speed benchmark, side by side in one process on the same random Panda poses.

Run: python scripts/bench/bench.py [--poses 100000] [--naive 2000] [--audit 1000000] [--skip-audit]
                             [--against REV] [--skip-first-run] [--only-measures]

First, on the Panda's 6-D task (``--poses`` poses): the measures from given Jacobians
(``fault_tolerance(J)``) against a plain vectorised NumPy baseline (``eigvalsh`` of each locked
joint's downdated Gram matrix ``J J^T - j_f j_f^T``, all poses stacked), and ftarm's batched
Jacobians alone, and two joints locked at once on the position task (the compiled kernel on J
without each joint against one SVD per pair). Then, for the 6-D pose task and the 3-D position
task, poses per second of:
- ftarm's batched path: compiled chain Jacobians + the compiled single-failure kernel,
  in chunks (``fault_tolerance(arm.jacobians(Q))``);
- the naive loop: Pinocchio ``computeFrameJacobian`` and one ``numpy.linalg.svd`` per
  locked column (``fJ``), pose by pose;
- roboticstoolbox-python, when installed (``pip install ".[bench]"``): ``jacob0`` and the
  same SVDs.
Then: Givens designs for (6, 60) and (50, 100), ``ftarm optimize panda`` end to end, and a
workspace audit of the Panda with ``--audit`` samples (time and peak memory).

``--against REV`` also times the compiled kernels of git revision REV against today's, on
the same Jacobians, interleaved (a refactoring must not slow them). The first-run section
times, in fresh processes with an empty numba cache: ``ftarm --help``, ``ftarm --version``,
``ftarm audit panda`` (needs no compiled kernel), the one-off compilation of the kernels,
and the same audit once they are cached.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import pinocchio as pin

import ftarm
from ftarm.designs.givens import givens_design


def naive_rate(arm: ftarm.Arm, Q: np.ndarray) -> tuple[float, np.ndarray]:
    """Poses per second of the naive loop, and its worst cases."""
    model = arm.kin.model
    data = model.createData()
    tip = model.getFrameId(arm.tip)
    rows = list(arm.task.rows)
    scale = arm.task.row_scale[:, None]
    m = arm.m
    worst = np.empty(len(Q))
    t0 = time.perf_counter()
    for i, q in enumerate(Q):
        J = pin.computeFrameJacobian(model, data, q, tip, pin.LOCAL_WORLD_ALIGNED)[rows] * scale
        worst[i] = min(
            np.linalg.svd(np.delete(J, f, axis=1), compute_uv=False)[m - 1]
            for f in range(J.shape[1])
        )
    return len(Q) / (time.perf_counter() - t0), worst


def rtb_rate(arm: ftarm.Arm, Q: np.ndarray) -> tuple[float, np.ndarray] | None:
    """Poses per second with roboticstoolbox-python's Panda, or None if not installed."""
    try:
        import roboticstoolbox as rtb
    except ImportError:
        return None
    robot = rtb.models.Panda()
    rows = list(arm.task.rows)
    scale = arm.task.row_scale[:, None]
    m = arm.m
    worst = np.empty(len(Q))
    t0 = time.perf_counter()
    for i, q in enumerate(Q):
        J = robot.jacob0(q)[rows] * scale
        worst[i] = min(
            np.linalg.svd(np.delete(J, f, axis=1), compute_uv=False)[m - 1]
            for f in range(J.shape[1])
        )
    return len(Q) / (time.perf_counter() - t0), worst


def numpy_worst_cases(J: np.ndarray, chunk: int = 8192) -> np.ndarray:
    """The NumPy baseline: eigvalsh of every locked joint's Gram matrix, all poses stacked.

    ``fJ fJ^T = J J^T - j_f j_f^T``, so the smallest locked singular value of joint f is the
    square root of the smallest eigenvalue of that downdated m x m matrix. Chunks keep the
    stacked (chunk, n, m, m) array in cache-sized memory; NumPy loops over it in C.
    """
    out = np.empty(len(J))
    for start in range(0, len(J), chunk):
        Jc = J[start : start + chunk]
        cols = Jc.transpose(0, 2, 1)  # (b, n, m): the columns j_f
        gram = Jc @ cols  # (b, m, m)
        locked = gram[:, None] - cols[:, :, :, None] * cols[:, :, None, :]
        low = np.linalg.eigvalsh(locked)[..., 0]
        out[start : start + chunk] = np.sqrt(np.maximum(low, 0.0)).min(axis=1)
    return out


def jacobi_sweeps(J: np.ndarray, lanes: int = 8) -> tuple[float, float]:
    """Sweeps of the kernel's one-sided Jacobi on R (``J^T = Q R``), per pose and in lockstep
    groups of ``lanes`` (the slowest pose of each group), replayed in NumPy across poses."""
    eps2, last2 = np.finfo(float).eps ** 2, 1e-20
    B = np.triu(np.linalg.qr(J.transpose(0, 2, 1), mode="r"))
    count, m = len(B), B.shape[1]
    done = np.zeros(count, dtype=np.int64)
    for sweep in range(1, 61):
        quiet = np.ones(count, dtype=bool)
        for p in range(m - 1):
            for q in range(p + 1, m):
                bp, bq = B[:, :, p].copy(), B[:, :, q].copy()
                a, b, c = (bp * bp).sum(1), (bq * bq).sum(1), (bp * bq).sum(1)
                turn = c * c > eps2 * a * b
                quiet &= ~(turn & (c * c >= last2 * a * b))
                zeta = (b - a) / (2.0 * np.where(turn, c, 1.0))
                t = np.where(zeta < 0, -1.0, 1.0) / (np.abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                cs = np.where(turn, 1.0 / np.sqrt(1.0 + t * t), 1.0)[:, None]
                sn = np.where(turn, cs[:, 0] * t, 0.0)[:, None]
                B[:, :, p], B[:, :, q] = cs * bp - sn * bq, sn * bp + cs * bq
        done[quiet & (done == 0)] = sweep
        if np.all(done > 0):
            break
    groups = done[: count // lanes * lanes].reshape(-1, lanes).max(axis=1)
    return float(done.mean()), float(groups.mean())


def newton_steps(J: np.ndarray) -> float:
    """Mean Newton steps of the kernel's secular solve per joint (NumPy replay, from NumPy's
    SVD of J): from the right, stopping when a step moves lambda by 2 eps of itself."""
    eps = np.finfo(float).eps
    m = J.shape[1]
    _, s, Vt = np.linalg.svd(J)
    dsq = (s**2)[:, None, :]  # (B, 1, m)
    w2 = (Vt[:, :m].transpose(0, 2, 1)) ** 2  # (B, n, m)
    N = np.sum(Vt[:, m:] ** 2, axis=1)  # (B, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        start = np.where(N[..., None] + w2 > 0, dsq * N[..., None] / (N[..., None] + w2), 0)
    lam0 = np.min(start, axis=-1)
    lam, live, steps = lam0.copy(), np.ones(N.shape, dtype=bool), np.zeros(N.shape)
    for _ in range(60):
        den = dsq - lam[..., None]
        use = (w2 > 0) & (den > 0)
        inv = np.where(use, 1.0 / np.where(use, den, 1.0), 0.0)
        A, A1 = np.sum(w2 * inv, -1), np.sum(w2 * inv * inv, -1)
        ok = live & (A > 0)
        invA = 1.0 / np.where(ok, A, 1.0)
        step = np.maximum((N * invA - lam) / (-N * A1 * invA * invA - 1.0), 0.0)
        new = np.minimum(np.maximum(lam - step, 0.0), lam0)
        steps += ok
        done = np.abs(new - lam) <= 2 * eps * np.maximum(new, eps * dsq[..., 0])
        lam = np.where(ok, new, lam)
        live = ok & ~done
        if not live.any():
            break
    return float(steps.mean())


def kernel_model(m: int, n: int, sweeps: float, steps: float) -> tuple[float, float]:
    """Flops (a multiply-add counted as two) and divisions or square roots per pose of the
    single-failure kernel: QR with Q accumulated, ``sweeps`` Jacobi sweeps, ``steps`` Newton
    steps per joint, right vectors, shares and directions."""
    cols = range(m)
    qr = sum(2 * (n - k) + 4 * (m - k) * (n - k) + 4 * n * (n - k) for k in cols)
    pairs = m * (m - 1) / 2
    jacobi = sweeps * pairs * (6 * m + 8 * m + 12)
    finish = 2 * n * m * m + 4 * n * m + n * (steps * (5 * m + 10) + 4 * m + 2 * m * m + 6 * m)
    roots = sweeps * pairs * 4 + n * (steps * (m + 2) + m + 2)
    return m * n + qr + jacobi + finish, roots


def cpu_mhz() -> float | None:
    """The first core's clock [MHz] as /proc/cpuinfo reports it, if it does."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.lower().startswith("cpu mhz"):
                    return float(line.split(":")[1])
    except (OSError, ValueError):
        return None
    return None


def scale_pass_ns(J: np.ndarray) -> tuple[float, float]:
    """CPU ns per pose [ns] of the kernel's scaled load (``_load_scaled``: the power-of-two
    scale and the transposed copy) and of the plain transposed copy alone, compiled alike."""
    import numba

    from ftarm._kernels.svd import _load_scaled

    @numba.njit
    def scaled(J: np.ndarray) -> float:
        m, n = J.shape[1], J.shape[2]
        Js, W = np.empty((m, n)), np.empty((n, m))
        acc = 0.0
        for b in range(J.shape[0]):
            acc += _load_scaled(J[b], Js, W) + W[0, 0]
        return acc

    @numba.njit
    def plain(J: np.ndarray) -> float:
        m, n = J.shape[1], J.shape[2]
        Js, W = np.empty((m, n)), np.empty((n, m))
        acc = 0.0
        for b in range(J.shape[0]):
            for j in range(m):
                for i in range(n):
                    Js[j, i] = W[i, j] = J[b, j, i]
            acc += W[0, 0]
        return acc

    scaled(J[:2])
    plain(J[:2])
    best = [float("inf"), float("inf")]
    for _ in range(3):
        for i, func in enumerate((scaled, plain)):
            t0 = time.process_time()
            func(J)
            best[i] = min(best[i], time.process_time() - t0)
    return best[0] / len(J) * 1e9, best[1] / len(J) * 1e9


def limit_lines(J: np.ndarray) -> None:
    """The kernel's CPU time per pose on one thread against the NumPy baseline's, and against
    the flops it has to do (the physical limit)."""
    import numba

    from ftarm._kernels.svd import _LANES, single_failure_batch

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        kernel, base = [], []
        for _ in range(3):  # CPU time: what the load takes from wall time does not count
            t0 = time.process_time()
            single_failure_batch(J, 1e-12)
            kernel.append(time.process_time() - t0)
            t0 = time.process_time()
            numpy_worst_cases(J)
            base.append(time.process_time() - t0)
    finally:
        numba.set_num_threads(threads)
    us = min(kernel) / len(J) * 1e6
    sample = J[:2048]
    per_pose, lockstep = jacobi_sweeps(sample, _LANES)
    steps = newton_steps(sample)
    flops, roots = kernel_model(J.shape[1], J.shape[2], lockstep, steps)
    print(
        f"  CPU time, one thread: kernel {us:.2f} us/pose, NumPy baseline "
        f"{min(base) / len(J) * 1e6:.2f} us/pose: {min(base) / min(kernel):.1f}x"
    )
    print(
        f"  kernel work per pose: {per_pose:.2f} Jacobi sweeps ({lockstep:.2f} in lockstep "
        f"groups of {_LANES}), {steps:.2f} Newton steps per joint; about {flops:,.0f} flops and "
        f"{roots:,.0f} divisions or square roots"
    )
    mhz = cpu_mhz()
    rate = flops / us / 1e3  # GFlop/s
    if mhz:
        peak_scalar, peak_vector = 4 * mhz / 1e3, 16 * mhz / 1e3
        floor = (flops / 4 + roots * 4) / mhz  # us: scalar FMA issue plus ~4 cycles a root
        print(
            f"  that is {rate:.2f} GFlop/s on one core of {mhz:.0f} MHz: {rate / peak_scalar:.0%} "
            f"of its scalar peak ({peak_scalar:.1f}), {rate / peak_vector:.0%} of its AVX2 peak "
            f"({peak_vector:.1f}); scalar floor about {floor:.2f} us/pose, "
            f"{us / floor:.1f}x away"
        )
    loaded, copied = scale_pass_ns(J)
    print(
        f"  the scale pass: loading with it {loaded:.0f} ns/pose, the plain copy {copied:.0f} "
        f"ns/pose: {(loaded - copied) / (us * 1e3):.1%} of the kernel's time"
    )
    out_bytes = 8 * (J.shape[1] + 4 * J.shape[2] + J.shape[1] * J.shape[2] + 5)
    print(
        f"  memory per pose: reads {8 * J.shape[1] * J.shape[2]} B, writes {out_bytes} B: "
        f"{(8 * J.shape[1] * J.shape[2] + out_bytes) / us / 1e3:.2f} GB/s at this rate "
        "(no limit: a core streams about 10 GB/s)"
    )


def load_average() -> str:
    """The load average, 1 / 5 / 15 minutes, and the cores this process may use."""
    one, five, fifteen = os.getloadavg()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"load average {one:.1f} / {five:.1f} / {fifteen:.1f} on {cores} cores"


def best_of(rounds: int, *calls: Callable[[], object]) -> list[float]:
    """Best wall time [s] of each call over ``rounds`` interleaved rounds."""
    best = [float("inf")] * len(calls)
    for _ in range(rounds):
        for i, call in enumerate(calls):
            t0 = time.perf_counter()
            call()
            best[i] = min(best[i], time.perf_counter() - t0)
    return best


def measures_section(poses: int) -> bool:
    """Measures from given Jacobians vs the NumPy baseline, and the Jacobians alone."""
    arm = ftarm.load_arm("panda")
    Q = arm.sample(poses, seed=1)
    J = np.ascontiguousarray(arm.jacobians(Q, method="compiled"))
    ftarm.fault_tolerance(J[:64], method="compiled")  # load the kernels
    ftarm.fault_tolerance(J[:64], method="compiled", directions=False)
    print(f"\nmeasures from given Jacobians (panda, task pose, {poses:,} poses, best of 3):")
    print(f"  {load_average()} (before)")
    t_ft, t_np, t_jac, t_values = best_of(
        3,
        lambda: ftarm.fault_tolerance(J),
        lambda: numpy_worst_cases(J),
        lambda: arm.jacobians(Q, method="compiled"),
        lambda: ftarm.fault_tolerance(J, directions=False),
    )
    ft = ftarm.fault_tolerance(J)
    err = np.max(np.abs(ft.worst_case - numpy_worst_cases(J)) / ft.sigma[:, 0])
    print(f"  {'path':<52} {'poses/s':>12} {'ratio':>8}")
    print(f"  {'ftarm fault_tolerance(J) (every measure)':<52} {poses / t_ft:>12,.0f}")
    print(
        f"  {'NumPy eigvalsh of J J^T - j_f j_f^T (worst case only)':<52} {poses / t_np:>12,.0f} "
        f"{t_np / t_ft:>7.1f}x"
    )
    print(
        f"  {'ftarm fault_tolerance(J, directions=False)':<52} {poses / t_values:>12,.0f} "
        f"{t_np / t_values:>7.1f}x (every measure but the worst directions)"
    )
    print(f"  {'ftarm batched Jacobians alone':<52} {poses / t_jac:>12,.0f}")
    print(f"  the measures take {t_ft / t_jac:.2f} times as long as the Jacobians they consume")
    print(
        f"  max |worst case ftarm - NumPy| / sigma_1 = {err:.1e} (the Gram matrix squares "
        "the condition number: NumPy's error, up to ~1e-8)"
    )
    limit_lines(J[:20_000])
    two_failures(Q[:20_000])
    print(f"  {load_average()} (after)")
    good = t_np / t_ft >= 10
    from ftarm._threads import kernel_threads

    print(
        f"  bar: >= 10x the NumPy baseline in wall time (ftarm's kernel on {kernel_threads()} "
        f"thread(s) at this load, NumPy's LAPACK calls on one): {'PASS' if good else 'FAIL'}"
    )
    return good


def two_failures(Q: np.ndarray) -> None:
    """Two joints locked at once on the Panda's position task (3 x 7, 21 pairs): the compiled
    kernel on J without each joint against one SVD per pair, and their largest difference."""
    arm = ftarm.load_arm("panda", task="position")
    J = np.ascontiguousarray(arm.jacobians(Q, method="compiled"))
    assert J.shape[1:] == (3, 7)
    ftarm.fault_tolerance(J[:64], 2, method="compiled")  # load the kernels
    t_fast, t_direct = best_of(
        3,
        lambda: ftarm.fault_tolerance(J, 2, method="compiled"),
        lambda: ftarm.fault_tolerance(J, 2, method="direct"),
    )
    fast = ftarm.fault_tolerance(J, 2, method="compiled")
    direct = ftarm.fault_tolerance(J, 2, method="direct")
    err = np.max(np.abs(fast.locked_sigma_min - direct.locked_sigma_min) / direct.sigma[:, :1])
    poses = len(J)
    print(f"  two failures, task position (3 x 7, 21 pairs), {poses:,} poses:")
    print(f"  {'  direct: one SVD per pair':<52} {poses / t_direct:>12,.0f}")
    print(
        f"  {'  compiled: the kernel on J without each joint':<52} {poses / t_fast:>12,.0f} "
        f"{t_direct / t_fast:>7.1f}x (max difference {err:.1e} of sigma_1)"
    )


def ftarm_rate(arm: ftarm.Arm, Q: np.ndarray, chunk: int = 16384) -> tuple[float, np.ndarray]:
    """Poses per second of ftarm's batched path, and its worst cases."""
    ftarm.fault_tolerance(arm.jacobians(Q[:8], method="compiled"), method="compiled")  # load
    worst = np.empty(len(Q))
    t0 = time.perf_counter()
    for i in range(0, len(Q), chunk):
        worst[i : i + chunk] = ftarm.fault_tolerance(arm.jacobians(Q[i : i + chunk])).worst_case
    return len(Q) / (time.perf_counter() - t0), worst


def _load_module(name: str, path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def reference_kernels(rev: str, folder: Path) -> tuple[ModuleType, ModuleType]:
    """The SVD and chain kernel modules of git revision ``rev`` (before or after the split)."""
    root = Path(__file__).resolve().parents[2]

    def show(path: str) -> str | None:
        out = subprocess.run(
            ["git", "-C", str(root), "show", f"{rev}:{path}"], capture_output=True, text=True
        )
        return out.stdout if out.returncode == 0 else None

    old = show("ftarm/_kernel.py")
    texts = (
        (old, old)
        if old is not None
        else (show("ftarm/_kernels/svd.py"), show("ftarm/_kernels/chain.py"))
    )
    modules = []
    for kind, text in zip(("svd", "chain"), texts, strict=True):
        if text is None:
            raise SystemExit(f"bench: revision {rev} has no ftarm kernels")
        path = folder / f"ref_{kind}.py"
        path.write_text(text, encoding="utf-8")
        modules.append(_load_module(f"ref_{kind}", path))
    return modules[0], modules[1]


def timed(func: Callable[..., object], *args: object) -> float:
    """Seconds [s] of one call."""
    t0 = time.perf_counter()
    func(*args)
    return time.perf_counter() - t0


def _difference(a: object, b: object) -> str:
    """How far two kernels' outputs are apart: identical, or the largest difference (relative
    to sigma_1 for the measures' first two outputs, sigma and the locked values)."""
    xs = a if isinstance(a, tuple) else (a,)
    ys = b if isinstance(b, tuple) else (b,)
    if all(np.array_equal(x, y) for x, y in zip(xs, ys, strict=True)):
        return "identical results"
    if len(xs) == 5:  # single_failure_measures: sigma, locked, directions, shares
        s1 = np.where(xs[0][:, :1] > 0, xs[0][:, :1], 1.0)
        values = max(float(np.max(np.abs(x - y) / s1)) for x, y in zip(xs[:2], ys[:2], strict=True))
        rest = max(float(np.max(np.abs(x - y))) for x, y in zip(xs[2:], ys[2:], strict=True))
        return f"max difference {values:.1e} sigma_1 (values), {rest:.1e} (directions, shares)"
    most = max(float(np.max(np.abs(x - y))) for x, y in zip(xs, ys, strict=True))
    return f"max difference {most:.1e}"


def compare_kernels(rev: str, poses: int) -> None:
    """Today's compiled kernels against revision ``rev``'s, same inputs, interleaved."""
    from ftarm._kernels.chain import chain_jacobians
    from ftarm._kernels.svd import single_failure_measures

    with tempfile.TemporaryDirectory() as tmp:
        ref_svd, ref_chain = reference_kernels(rev, Path(tmp))
        arm = ftarm.load_arm("panda")
        Q = np.ascontiguousarray(arm.sample(poses, seed=1))
        chain = arm._chain
        assert chain is not None
        J = np.ascontiguousarray(arm.jacobians(Q, method="compiled"))
        single_failure_measures(J[:8])
        ref_svd.single_failure_measures(J[:8])
        chain_jacobians(Q[:8], *chain)
        ref_chain.chain_jacobians(Q[:8], *chain)
        print(f"\ncompiled kernels against revision {rev} (panda, {poses:,} poses, best of 3):")
        print(f"  {'kernel':<28} {'now [s]':>9} {rev[:12]:>12} {'now / then':>11}")
        pairs = (
            (
                "single_failure_measures",
                single_failure_measures,
                ref_svd.single_failure_measures,
                J,
            ),
            ("chain_jacobians", chain_jacobians, ref_chain.chain_jacobians, Q),
        )
        for label, new, old, x in pairs:
            args = (x,) if label.startswith("single") else (x, *chain)
            now, then = [], []
            for _ in range(3):  # interleaved
                now.append(timed(new, *args))
                then.append(timed(old, *args))
            a, b = new(*args), old(*args)
            print(
                f"  {label:<28} {min(now):>9.3f} {min(then):>12.3f} {min(now) / min(then):>11.2f}"
                f"  {_difference(a, b)}"
            )
            now_cpu, then_cpu = _cpu_one_thread(new, old, args)
            print(
                f"  {'  one thread, CPU time':<28} {now_cpu:>9.3f} {then_cpu:>12.3f} "
                f"{now_cpu / then_cpu:>11.2f}  (best of 5: the load does not move it)"
            )


def _cpu_one_thread(
    new: Callable[..., object], old: Callable[..., object], args: tuple[object, ...]
) -> tuple[float, float]:
    """Best CPU seconds [s] of ``new(*args)`` and ``old(*args)`` on one numba thread, in turn."""
    import numba

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    best = [float("inf"), float("inf")]
    try:
        for _ in range(5):
            for i, func in enumerate((new, old)):
                t0 = time.process_time()
                func(*args)
                best[i] = min(best[i], time.process_time() - t0)
    finally:
        numba.set_num_threads(threads)
    return best[0], best[1]


def _seconds(argv: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, capture_output=True, env=env)
    return time.perf_counter() - t0


def first_run() -> None:
    """Fresh processes with an empty numba cache: what a user waits for after an install."""
    exe = [sys.executable, "-m", "ftarm"]
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        rows = [
            ("ftarm --help", _seconds([*exe, "--help"], env)),
            ("ftarm --version", _seconds([*exe, "--version"], env)),
            ("ftarm audit panda (empty numba cache)", _seconds([*exe, "audit", "panda"], env)),
        ]
        code = "import ftarm._kernels as k; print(k.warm_up())"
        t0 = time.perf_counter()
        out = subprocess.run(
            [sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env
        )
        rows.append(("compiling the batch kernels (once)", time.perf_counter() - t0))
        rows.append(("  of which numba compiling", float(out.stdout)))
        rows.append(("loading them from the cache", _seconds([sys.executable, "-c", code], env)))
        batch = [*exe, "audit", "panda", "--samples", "1000", "--json"]
        rows.append(("ftarm audit panda --samples 1000 (cached)", _seconds(batch, env)))
    print("\nfirst run (fresh processes, empty numba cache, wall time):")
    for label, seconds in rows:
        print(f"  {label:<44} {seconds:>7.2f} s")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=100_000, help="Poses for ftarm's path.")
    parser.add_argument("--naive", type=int, default=2_000, help="Poses for the loops.")
    parser.add_argument("--audit", type=int, default=1_000_000, help="Workspace audit samples.")
    parser.add_argument("--skip-audit", action="store_true")
    parser.add_argument("--against", metavar="REV", help="Also time REV's compiled kernels.")
    parser.add_argument("--skip-first-run", action="store_true")
    parser.add_argument(
        "--only-measures", action="store_true", help="Only the measures and the naive loop."
    )
    args = parser.parse_args()
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}, pinocchio {pin.__version__}; "
        f"{load_average()}"
    )
    ok = measures_section(args.poses)
    for task in ("pose", "position"):
        arm = ftarm.load_arm("panda", task=task)
        Q = arm.sample(args.poses, seed=1)
        # Interleaved rounds, best of three each: the machine is shared, and interleaving
        # spreads any disturbance over both paths; the best run is the least disturbed.
        fast_runs, slow_runs, rtb_runs = [], [], []
        for _ in range(3):
            fast_runs.append(ftarm_rate(arm, Q))
            slow_runs.append(naive_rate(arm, Q[: args.naive]))
            rtb_runs.append(rtb_rate(arm, Q[: args.naive]))
        fast, fast_worst = max(fast_runs, key=lambda r: r[0])
        slow, slow_worst = max(slow_runs, key=lambda r: r[0])
        rtb = None if rtb_runs[0] is None else max(rtb_runs, key=lambda r: r[0])  # type: ignore[arg-type, return-value]
        err = float(np.max(np.abs(fast_worst[: args.naive] - slow_worst)))
        print(f"\npanda, task {task} (m = {arm.m}):")
        print(f"  {'path':<44} {'poses/s':>12} {'ftarm is':>9}")
        print(f"  {'ftarm batched (compiled)':<44} {fast:>12,.0f} {'':>9}")
        print(
            f"  {'naive loop (pinocchio + numpy SVD per fJ)':<44} {slow:>12,.0f} "
            f"{fast / slow:>8.1f}"
        )
        if rtb is None:
            print(f"  {'roboticstoolbox-python':<44} {'not installed (pip install .[bench])':>21}")
        else:
            print(
                f"  {'roboticstoolbox-python (jacob0 + SVDs)':<44} {rtb[0]:>12,.0f} "
                f"{fast / rtb[0]:>8.1f}"
            )
        print(f"  max |worst case ftarm - naive| = {err:.1e}; {load_average()}")
        if task == "pose":
            ok &= fast / slow >= 50
            print(f"  bar: >= 50x the naive loop: {'PASS' if fast / slow >= 50 else 'FAIL'}")
            if rtb is not None:
                ok &= fast / rtb[0] >= 25
                print(f"  bar: >= 25x roboticstoolbox: {'PASS' if fast / rtb[0] >= 25 else 'FAIL'}")

    if args.against:
        compare_kernels(args.against, args.poses)
    if args.only_measures:
        print(f"\n{load_average()}")
        print("\nall bars met" if ok else "\nSOME BARS MISSED")
        return 0 if ok else 1

    print("\nGivens designs:")
    for m, n, bar in ((6, 60, 1.0), (50, 100, None)):
        t0 = time.perf_counter()
        d = givens_design(m, n, seed=0)
        dt = time.perf_counter() - t0
        verdict = "" if bar is None else f" (bar: < {bar:g} s) {'PASS' if dt < bar else 'FAIL'}"
        ok &= bar is None or dt < bar
        print(f"  ({m}, {n}): {dt:.3f} s, {d.sweeps} sweeps{verdict}")

    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "ftarm", "optimize", "panda", "--json"],
        check=True,
        capture_output=True,
    )
    print(f"\nftarm optimize panda (defaults), end to end: {time.perf_counter() - t0:.2f} s")

    if not args.skip_audit:
        arm = ftarm.load_arm("panda")
        t0 = time.perf_counter()
        ws = ftarm.audit_workspace(arm, args.audit, seed=0)
        dt = time.perf_counter() - t0
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        good = dt < 30 if args.audit == 1_000_000 else True
        ok &= good
        print(
            f"workspace audit, panda, {args.audit:,} samples: {dt:.1f} s, median worst case "
            f"{ws.worst_case_distribution.median:.4f}; peak RSS of this process {rss:.0f} MB"
            + (f" (bar: < 30 s) {'PASS' if good else 'FAIL'}" if args.audit == 1_000_000 else "")
        )
    if not args.skip_first_run:
        first_run()
    print(f"\n{load_average()}")
    print("\nall bars met" if ok else "\nSOME BARS MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
