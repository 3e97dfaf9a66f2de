"""Numba's inliner with one copy of each callee scope (``ftarm._kernels.inlining``): it
compiles the very same code, faster, and only while ftarm compiles its kernels."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numba
import pytest
from numba.core import inline_closurecall

import ftarm._kernels as kernels
from ftarm._kernels.inlining import applies, one_copy_of_each_scope


def _version() -> tuple[int, int]:
    major, minor = numba.__version__.split(".")[:2]
    return int(major), int(minor)


def test_the_installed_numba_has_the_inliner_it_knows() -> None:
    """On the numba releases it was written for, the faster copy applies (on a later one it
    may not, and then numba is left alone: the next test)."""
    if _version() <= (0, 68):
        assert applies()


def test_the_inliner_is_swapped_only_within_the_block_and_restored_after_an_error() -> None:
    original = inline_closurecall.InlineWorker.inline_ir
    with one_copy_of_each_scope() as swapped:
        inside = inline_closurecall.InlineWorker.inline_ir
        assert swapped == applies()
        assert (inside is not original) == swapped
    assert inline_closurecall.InlineWorker.inline_ir is original
    with pytest.raises(RuntimeError, match="stop"), one_copy_of_each_scope():
        raise RuntimeError("stop")
    assert inline_closurecall.InlineWorker.inline_ir is original


#: LLVM IR with its symbols' names left out: numba mangles into them tags that differ from one
#: process to the next (with the same code), and the length of a message naming one.
_PLAIN = r"""
import re
def _plain(ir):
    ir = re.sub(r"_ZN[A-Za-z0-9_]+", "SYM", ir)
    return re.sub(r'\[[0-9]+ x i8\] c"missing Environment: SYM\\00"', "MSG", ir)
"""

#: Compiles a kernel whose helpers are inlined, in loops and branches (many blocks), with or
#: without the faster copy (argv[1]), and prints a hash of its LLVM IR and of its results.
_SMALL = """
import hashlib, sys
import numba as nb
import numpy as np
from ftarm._kernels.inlining import one_copy_of_each_scope

@nb.njit(inline="always")
def inner(x, k):
    s = 0.0
    for i in range(x.shape[0]):
        s += x[i] * k if x[i] > 0 else -x[i]
    return s

@nb.njit(inline="always")
def middle(x):
    t = 0.0
    for k in range(3):
        t += inner(x, k) if k != 1 else inner(x, -k)
    return t

@nb.njit
def kernel(x):
    out = np.empty(x.shape[0])
    for j in range(x.shape[0]):
        out[j] = middle(x[j:]) + inner(x[:j], 2.0)
    return out

x = np.linspace(-1.0, 2.0, 17)
if sys.argv[1] == "faster":
    with one_copy_of_each_scope() as swapped:
        assert swapped
        y = kernel(x)
else:
    y = kernel(x)
ir = _plain(kernel.inspect_llvm(kernel.signatures[0]))
print(hashlib.sha1(ir.encode()).hexdigest(), hashlib.sha1(y.tobytes()).hexdigest())
"""

#: Compiles steps of the measures kernel (argv[2:]), with or without the faster copy
#: (argv[1]), into an empty cache, and prints a hash of their LLVM IR.
_STEPS = """
import hashlib, sys
from ftarm._kernels import svd
from ftarm._kernels.inlining import one_copy_of_each_scope
kernel = {"sweeps": svd._sweeps_kernel, "roots": svd._roots_kernel,
          "directions": svd._directions_kernel}
for step in sys.argv[2:]:
    if sys.argv[1] == "faster":
        with one_copy_of_each_scope():
            svd.compile_step(step)
    else:
        svd.compile_step(step)
    dispatcher = kernel[step]
    ir = _plain(dispatcher.inspect_llvm(dispatcher.signatures[0]))
    print(step, hashlib.sha1(ir.encode()).hexdigest())
"""


def _run(code: str, args: list[str], cache: Path) -> str:
    env = {
        **os.environ,
        "NUMBA_CACHE_DIR": str(cache),
        "PYTHONPATH": str(Path(kernels.__file__).resolve().parents[2]),
    }
    out = subprocess.run(
        [sys.executable, "-c", _PLAIN + code, *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=cache.parent,
        check=True,
    )
    return out.stdout


@pytest.mark.skipif(not applies(), reason="this numba's inliner is left alone")
def test_nested_inlined_helpers_compile_to_the_same_llvm_ir_and_bits(tmp_path: Path) -> None:
    plain = _run(_SMALL, ["plain"], tmp_path / "plain")
    faster = _run(_SMALL, ["faster"], tmp_path / "faster")
    assert len(plain.split()) == 2
    assert plain == faster


@pytest.mark.slow
@pytest.mark.skipif(not applies(), reason="this numba's inliner is left alone")
def test_the_measures_steps_compile_to_the_same_llvm_ir(tmp_path: Path) -> None:
    """The steps that inline the most helpers: each process compiles them into its own empty
    cache, one with numba's inliner as it is, one with the faster copy."""
    steps = ["sweeps", "directions"]
    plain = _run(_STEPS, ["plain", *steps], tmp_path / "plain")
    faster = _run(_STEPS, ["faster", *steps], tmp_path / "faster")
    assert [line.split()[0] for line in plain.splitlines()] == steps
    assert all(len(line.split()[1]) == 40 for line in plain.splitlines())
    assert plain == faster
