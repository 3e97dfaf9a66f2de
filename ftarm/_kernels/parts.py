"""The separately compiled parts of a kernel, and the exact signatures the kernel calls them with.

A part is an ``njit`` function of the kernel's module that the kernel (or another part) calls
and that numba compiles and caches on its own: every one not marked ``inline="always"`` (those
are inlined into their caller and have no code of their own). Numba compiles the parts one
after the other, on one core, when the kernel's type inference reaches them, and loads a part
that its cache holds already: so another process can compile some of them first, at the same
time, and the kernel's own compilation then only loads them (and links itself).

A part must be compiled for the very types the kernel passes it (an array in layout ``'A'``,
say a column ``J[:, f]``, is another specialisation than the ``'C'`` one, compiled again). They
are found without a compiler: the kernel's Python source runs on a small batch, each part
replaced by a recorder of ``numba.typeof`` of its arguments (0.07 s for the measures kernel),
so the list follows the module's code; nothing is written by hand. The one way NumPy and numba
can disagree is a slice NumPy finds contiguous by chance of the sample's shape (numba types a
slice by its form, not its shape): the sample batches avoid sizes of one, and
``tests/kernels/test_warm_up.py`` checks that a real call then adds no specialisation.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any


def _dispatchers(module: types.ModuleType) -> dict[str, Any]:
    """The module's own numba dispatchers by name (not those it imports)."""
    from numba.core.registry import CPUDispatcher

    return {
        name: obj
        for name, obj in vars(module).items()
        if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == module.__name__
    }


def _inline(dispatcher: Any) -> bool:
    return bool(dispatcher.targetoptions.get("inline") == "always")


def traced_calls(module: types.ModuleType, entry: str, args: tuple[Any, ...]) -> dict[str, list]:
    """Run ``module.entry(*args)`` as plain Python and record each call of a part.

    Every function and dispatcher of ``module`` runs as its Python source (inline ones as
    plain functions, the others through a recorder), so nothing is compiled. NumPy scalars
    become Python ones where a part is entered (numba's integers pass where Python's
    ``math`` wants an ``int``).

    Returns:
        Each called dispatcher's name (the kernel's too) and its argument types (numba's
        types, in the order first seen, each once).
    """
    import numba
    import numpy as np

    seen: dict[str, list] = {}
    space = dict(vars(module))

    def plain(func: Any) -> Any:
        return types.FunctionType(
            func.__code__, space, func.__name__, func.__defaults__, func.__closure__
        )

    def recorder(name: str, body: Callable[..., Any]) -> Callable[..., Any]:
        def call(*values: Any) -> Any:
            sig = tuple(numba.typeof(value) for value in values)
            if sig not in seen.setdefault(name, []):
                seen[name].append(sig)
            return body(*(v.item() if isinstance(v, np.generic) else v for v in values))

        return call

    for name, obj in _dispatchers(module).items():
        body = plain(obj.py_func)
        space[name] = body if _inline(obj) else recorder(name, body)
    for name, obj in vars(module).items():
        if isinstance(obj, types.FunctionType) and obj.__module__ == module.__name__:
            space[name] = plain(obj)
    space[entry](*args)
    return seen


def weight(module: types.ModuleType, name: str) -> int:
    """A part's size, the measure of its compile time: the bytes of its bytecode and of the
    inline functions it calls (each once), which numba compiles into it."""
    found = _dispatchers(module)
    todo, done, total = [name], set(), 0
    while todo:
        current = todo.pop()
        if current in done:
            continue
        done.add(current)
        code = found[current].py_func.__code__
        total += len(code.co_code)
        todo += [n for n in code.co_names if n in found and _inline(found[n])]
    return total


def parts(module: types.ModuleType, kernel: str, entry: str, args: tuple[Any, ...]) -> list:
    """The parts of ``module.kernel`` with their signatures, largest first (:func:`weight`),
    as ``(dispatcher, signature)`` pairs, found by :func:`traced_calls` of ``entry(*args)``."""
    found = _dispatchers(module)
    calls = traced_calls(module, entry, args)
    pairs = [(name, sig) for name, sigs in calls.items() if name != kernel for sig in sigs]
    pairs.sort(key=lambda pair: -weight(module, pair[0]))  # stable: call order among equals
    return [(found[name], sig) for name, sig in pairs]
