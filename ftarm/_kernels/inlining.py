"""Numba's inliner without its quadratic copy: a fifth less compile time, the same code.

The measures' steps inline their helpers (``inline="always"``, see
:func:`ftarm._kernels.svd._run_steps` for why). Numba's ``InlineWorker.inline_ir`` copies the
callee's IR block by block, each block with ``copy.deepcopy`` of its own, so the callee's
scope (every local variable) is copied once per block: the time grows with blocks times
variables, and was about a fifth of the compile of ftarm's kernels (numba issue 8989,
numba-cuda issue 688). :func:`one_copy_of_each_scope` runs a compilation with the same method
copying all blocks with one memo, so the scope is copied once and shared by the copied blocks,
as it is by the blocks it copies: the copy has the same structure, the compiled code is the
same (``tests/kernels/test_inlining.py`` compares the LLVM IR and the results bit for bit).

It swaps the method only while ftarm compiles its own kernels (:func:`ftarm._kernels._compile`,
the warm-up and its helper processes), and only where numba's method holds the very line it
replaces; on any other numba it leaves the inliner alone (the compile is then only slower).
"""

from __future__ import annotations

import contextlib
import inspect
import textwrap
import threading
from collections.abc import Callable, Iterator
from typing import Any

#: The line of numba's ``InlineWorker.inline_ir`` that copies one block (as in numba 0.68).
_BLOCK_COPY = "new_block = copy.deepcopy(the_ir.blocks[block_label])"

#: The line before the loop, after which the shared memo is made.
_BLOCKS_RESET = "kernel_copy.blocks = {}\n"

_lock = threading.RLock()
_cache: dict[str, Any] = {}


def _with_one_memo() -> tuple[Callable[..., Any], Callable[..., Any]] | None:
    """Numba's ``inline_ir`` and the same method with one memo for all blocks, or ``None``
    where numba's source is not the one known here."""
    if "pair" in _cache:
        pair: tuple[Callable[..., Any], Callable[..., Any]] | None = _cache["pair"]
        return pair
    pair = None
    try:
        from numba.core import inline_closurecall as module

        original = module.InlineWorker.inline_ir
        source = textwrap.dedent(inspect.getsource(original))
    except (ImportError, AttributeError, OSError, TypeError):
        source = ""
    if source.count(_BLOCK_COPY) == 1 and source.count(_BLOCKS_RESET) == 1:
        indent = source.split(_BLOCKS_RESET)[0].rsplit("\n", 1)[-1]
        source = source.replace(_BLOCKS_RESET, f"{_BLOCKS_RESET}{indent}memo = {{}}\n")
        source = source.replace(_BLOCK_COPY, _BLOCK_COPY.replace("])", "], memo)"))
        names: dict[str, Any] = {}
        exec(compile(source, module.__file__ or "inline_closurecall.py", "exec"),
             module.__dict__, names)  # fmt: skip
        pair = (original, names["inline_ir"])
    _cache["pair"] = pair
    return pair


def applies() -> bool:
    """Whether the installed numba's inliner is the one :func:`one_copy_of_each_scope` knows."""
    return _with_one_memo() is not None


@contextlib.contextmanager
def one_copy_of_each_scope() -> Iterator[bool]:
    """Within the block, numba's inliner copies a callee's scope once instead of once per
    block; yields whether it does (``False``: numba's method left as it is)."""
    pair = _with_one_memo()
    if pair is None:
        yield False
        return
    from numba.core import inline_closurecall as module

    original, faster = pair
    with _lock:
        module.InlineWorker.inline_ir = faster  # type: ignore[method-assign]
        try:
            yield True
        finally:
            module.InlineWorker.inline_ir = original  # type: ignore[method-assign]
