"""What a command compiles, and the warm-up that compiles it in helper processes.

The first batch command after an install compiles its kernels; ``ftarm._kernels.KERNELS``
names every compiled kernel, the commands say which they need (``BATCH``, ``MAP``,
``IK``) and start compiling them in helper processes while they load the arm. These
tests check the lists against what the code paths really compile, that the warm-up compiles
the very specialisation the code uses (one per kernel), that it leaves no process behind, and
that the block kernels give the serial kernel's results bit for bit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numba
import numpy as np
import pytest

import ftarm._kernels as kernels
from ftarm._kernels import (
    BATCH,
    IK,
    KERNELS,
    MAP,
    VALUES,
    WORKSPACE,
    missing_kernels,
    start_warm_up,
)
from ftarm._kernels import chain as chain_k
from ftarm._kernels import tips as tips_k
from ftarm.arm.arm import load_arm

#: Prints, for each kernel of KERNELS, the signatures its dispatcher holds after the code
#: given as argv[1] ran (with the commands' own warm-up turned off, so that only what the code
#: path calls is compiled) and every kernel of argv[2:] was warmed (``_compile``) on top.
_SIGNATURES = """
import json, sys
import ftarm._kernels as k
import ftarm.cli.arms, ftarm.cli.map, ftarm.cli.reach, ftarm.cli.search
for module in (ftarm.cli.arms, ftarm.cli.map, ftarm.cli.reach, ftarm.cli.search):  # no warm-up
    module.compile_kernels_once = module.start_compiling = lambda *args: None
exec(sys.argv[1])
for name in sys.argv[2:]:
    k._compile(name)
out = {}
for name, (module, function, _) in k.KERNELS.items():
    mod = sys.modules.get(f"ftarm._kernels.{module}")
    out[name] = [] if mod is None else [str(s) for s in getattr(mod, function).signatures]
print(json.dumps(out))
"""


def _signatures(code: str, warm: tuple[str, ...], tmp_path: Path) -> dict[str, list[str]]:
    """Run ``code`` in a fresh process (this checkout, the suite's cache), then warm ``warm``."""
    env = {**os.environ, "PYTHONPATH": str(Path(kernels.__file__).resolve().parents[2])}
    out = subprocess.run(
        [sys.executable, "-c", _SIGNATURES, code, *warm],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        check=True,
    )
    result: dict[str, list[str]] = json.loads(out.stdout.splitlines()[-1])
    return result


_MAP_CODE = (
    "from ftarm.cli import main\n"
    "main(['map', 'panda', '--task', 'position', '--no-collisions', '--region',"
    " '0.3:0.5,-0.1:0.1,0.3:0.5', '--cube-size', '0.1', '--samples', '4096', '--out', 'out'])"
)
_AUDIT_CODE = (
    "from ftarm.cli import main\nmain(['audit', 'panda', '--samples', '4096', '--out', 'out'])"
)
_REACH_CODE = (
    "from ftarm.cli import main\n"
    "main(['reach', 'panda', '--region', '0.4:0.5,-0.05:0.05,0.3:0.4', '--cube-size', '0.1',"
    " '--starts', '2', '--angles', '3', '--bisections', '0', '--out', 'out'])"
)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("code", "names"), [(_MAP_CODE, MAP), (_AUDIT_CODE, WORKSPACE), (_REACH_CODE, IK)]
)
def test_a_command_compiles_what_it_warms_one_specialisation_each(
    code: str, names: tuple[str, ...], tmp_path: Path
) -> None:
    """The kernels a command's code path calls are those it warms (``MAP``, ``WORKSPACE``,
    ``IK``), no fewer and no more (a workspace audit needs no worst directions, so it never
    compiles their step), and warming them afterwards adds no second
    specialisation: the warm-up compiles the very code the command runs, so a warm cache
    leaves nothing to compile."""
    seen = _signatures(code, names, tmp_path)
    used = {name for name, sigs in seen.items() if sigs}
    assert used == set(names), seen
    assert all(len(seen[name]) == 1 for name in names), seen


def test_every_kernel_list_names_known_kernels() -> None:
    for names in (BATCH, WORKSPACE, MAP, IK):
        assert set(names) <= set(KERNELS)
    assert set(BATCH) <= set(MAP) and set(WORKSPACE) <= set(BATCH)
    assert set(kernels.MEASURES) - set(VALUES) == {"measures_directions"}
    assert not set(BATCH) & set(IK)  # reach measures nothing: no measures kernel to wait for


def test_the_measures_kernels_are_the_steps_of_the_measures() -> None:
    """What a warm-up compiles for the measures is every step the kernel runs, in order."""
    from ftarm._kernels import svd

    assert tuple(f"measures_{step}" for step in svd.STEPS) == kernels.MEASURES
    assert tuple(f"measures_{step}" for step in svd.VALUE_STEPS) == VALUES
    for name in kernels.MEASURES:
        module, function, _ = KERNELS[name]
        assert module == "svd" and hasattr(svd, function)


def test_shares_balance_the_estimates_longest_first() -> None:
    names = (*MAP, *IK)
    shares = kernels._shares(names, 2)
    assert sorted(n for share in shares for n in share) == sorted(names)
    assert shares[0][0] == max(names, key=lambda n: KERNELS[n][2])
    loads = [sum(KERNELS[n][2] for n in share) for share in shares]
    assert max(loads) - min(loads) <= max(KERNELS[n][2] for n in names)
    assert kernels._shares(("chain_jacobians",), 4) == [["chain_jacobians"]]
    assert kernels._shares((), 2) == []


def test_no_warm_up_when_the_cache_holds_the_kernels() -> None:
    kernels.warm_up(("chain_jacobians",))  # the suite's cache
    assert start_warm_up(("chain_jacobians",)) is None


def _marked(mark: str) -> list[int]:
    """The pids of live processes whose environment holds ``mark``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if mark.encode() in (entry / "environ").read_bytes():
                found.append(int(entry.name))
        except OSError:
            continue
    return found


def _seen(mark: str, count: int) -> list[int]:
    """The pids of :func:`_marked`, once at least ``count`` are: a process that ``Popen`` has
    just started can still show an empty environment (the kernel closes the exec pipe, which
    ``Popen`` waits for, before it writes the new program's environment; seen on a loaded
    machine, 6 times in 300), so this looks again for up to a minute, a bound and not a timing."""
    deadline = time.monotonic() + 60
    found = _marked(mark)
    while len(found) < count and time.monotonic() < deadline:
        time.sleep(0.05)
        found = _marked(mark)
    return found


@pytest.mark.slow
def test_stop_ends_the_helpers_and_the_cache_is_still_usable(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A warm-up ended at once (a command that needed no kernel) leaves no process, and the
    cache it may have half filled still serves: a later warm-up compiles what is missing."""
    mark = f"FTARM_TEST_{uuid.uuid4().hex}"
    monkeypatch.setenv(mark, "1")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    warm = start_warm_up(("chain_jacobians", "chain_tip_poses"))
    assert warm is not None and warm.running()
    assert set(warm.compiling) == {"chain_jacobians", "chain_tip_poses"}
    assert _seen(mark, 1)
    warm.stop()
    assert not warm.running()
    assert _marked(mark) == []
    again = start_warm_up(("chain_jacobians", "chain_tip_poses"))
    assert again is not None
    assert len(again.mine) == 1  # the lighter share here, the other in a helper
    again.finish()
    # the helper (a fresh process, which reads NUMBA_CACHE_DIR) wrote its kernel there; this
    # process had its own share in memory already (the suite's cache), so wrote none
    theirs = tuple(name for name in again.compiling if name not in again.mine)
    assert theirs and missing_kernels(theirs) == ()


def test_a_helper_ends_when_its_command_is_killed(tmp_path: Path) -> None:
    """A command killed while its helpers compile (``kill -9``, a crash) leaves no helper
    behind: each watches the process that started it."""
    mark = f"FTARM_TEST_{uuid.uuid4().hex}"
    env = {
        **os.environ,
        mark: "1",
        "NUMBA_CACHE_DIR": str(tmp_path),
        "PYTHONPATH": str(Path(kernels.__file__).resolve().parents[2]),
    }
    code = (
        "import os, sys, ftarm._kernels as k\n"
        "w = k.start_warm_up(('measures_finish', 'chain_kinematics'))\n"
        "print(len(w._helpers), flush=True)\n"
        "sys.stdin.readline()\n"
        "os._exit(1)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env
    )
    assert proc.stdout is not None and proc.stdin is not None
    assert int(proc.stdout.readline()) >= 1
    assert len(_seen(mark, 2)) >= 2  # the command and its helpers
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 120  # a bound, not a timing: the helpers notice in 0.2 s
    while _marked(mark) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _marked(mark) == []


@pytest.mark.parametrize("threads", [1, 2])
def test_block_kernels_match_the_serial_kernel_bit_for_bit(
    threads: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The Jacobians and tip poses in blocks on threads are the serial kernel's to the bit
    (the same inline helpers, each pose's arithmetic its own), whatever the blocks."""
    arm = load_arm("panda")
    chain = arm._chain
    assert chain is not None
    Q = arm.sample(2 * 13 + 5, seed=3)
    R, p, J = chain_k.chain_kinematics(np.ascontiguousarray(Q), *chain)
    before = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        for block in (13, chain_k.BLOCK):
            monkeypatch.setattr(chain_k, "BLOCK", block)
            monkeypatch.setattr(tips_k, "BLOCK", block)
            assert chain_k.chain_jacobians(Q, *chain).tobytes() == J.tobytes()
            pos, rot = tips_k.chain_tip_poses(Q, *chain)
            assert pos.tobytes() == p.tobytes() and rot.tobytes() == R.tobytes()
        assert chain_k.chain_jacobians(Q[:0], *chain).shape == (0, 6, arm.n)
    finally:
        numba.set_num_threads(before)


@pytest.mark.slow
def test_an_early_answer_waits_for_no_compiler_and_leaves_no_helper(tmp_path: Path) -> None:
    """``optimize srs_7r`` needs no search (its worst case is structurally zero): with an
    empty cache it says nothing about compiling, and the helpers its start began are gone
    when it exits."""
    mark = f"FTARM_TEST_{uuid.uuid4().hex}"
    env = {
        **os.environ,
        mark: "1",
        "NUMBA_CACHE_DIR": str(tmp_path),
        "PYTHONPATH": str(Path(kernels.__file__).resolve().parents[2]),
    }
    out = subprocess.run(
        [sys.executable, "-m", "ftarm", "optimize", "srs_7r"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        check=True,
    )
    assert "compil" not in out.stderr, out.stderr
    assert _marked(mark) == []


@pytest.mark.slow
def test_compiling_the_block_kernels_prints_nothing(tmp_path: Path) -> None:
    """The block kernels use numba's parallel pipeline without a parallel loop; numba's
    warning that it made none must not reach a first run's stderr."""
    env = {
        **os.environ,
        "NUMBA_CACHE_DIR": str(tmp_path),
        "PYTHONPATH": str(Path(kernels.__file__).resolve().parents[2]),
    }
    code = (
        "import ftarm._kernels as k; k._compile('chain_jacobians'); k._compile('chain_tip_poses')"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path
    )
    assert out.returncode == 0 and out.stderr == "", out.stderr
    assert len(list(tmp_path.rglob("*_kernel-*.nbi"))) == 2  # compiled there, not loaded


#: Computes the batch measures and Jacobians of fixed Panda poses (near-singular and scaled
#: ones among them) and writes every output array to the .npz file argv[1].
_BATCH_BITS = """
import sys
import numpy as np
from ftarm._kernels import svd
from ftarm.arm.arm import load_arm
arm = load_arm("panda")
Q = arm.sample(600, seed=11)
Q[:50, 3] = 0.0  # the elbow stretched out: near-singular poses
J = np.ascontiguousarray(arm.jacobians(Q, method="compiled"))
J[50:100] *= 1e-300
J[100:150] *= 1e300
out = svd.single_failure_batch(J, 1e-12)
np.savez(sys.argv[1], J, *out)
"""


@pytest.mark.slow
def test_a_kernel_compiled_in_the_process_and_loaded_from_the_cache_agree_bit_for_bit(
    tmp_path: Path,
) -> None:
    """The first run (kernels compiled in the process) and every later one (loaded from the
    cache) compute the same bits: a Dask worker, a helper process or a second run agrees with
    the process that compiled. (Numba re-optimises a compiled callee linked into its caller, so
    the cached caller's code differed from the one compiled in the process: the measures'
    fast-math steps are kernels no compiled function calls.)"""
    env = {
        **os.environ,
        "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
        "PYTHONPATH": str(Path(kernels.__file__).resolve().parents[2]),
    }
    for run in ("compiled", "loaded"):
        subprocess.run(
            [sys.executable, "-c", _BATCH_BITS, str(tmp_path / f"{run}.npz")],
            env=env,
            cwd=tmp_path,
            check=True,
        )
        # the first run compiled every step and wrote it to the empty cache
        for name in BATCH:
            module, function, _ = KERNELS[name]
            assert list((tmp_path / "cache").rglob(f"{module}.{function}-*.nbi")), name
    compiled = np.load(tmp_path / "compiled.npz")
    loaded = np.load(tmp_path / "loaded.npz")
    assert compiled.files == loaded.files
    for name in compiled.files:
        assert compiled[name].tobytes() == loaded[name].tobytes(), name
