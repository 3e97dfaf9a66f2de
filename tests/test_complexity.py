"""No function or method in ``ftarm/`` has a cyclomatic complexity above :data:`LIMIT` (radon).

Measured as ``radon cc -s ftarm`` measures it: every function, method and closure on its own
(a closure's branches do not count towards the function that holds it). Split a function that
grows past the limit into small named helpers.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import pytest
from radon.complexity import cc_visit

#: The largest cyclomatic complexity a function may have.
LIMIT = 15

PACKAGE = Path(__file__).resolve().parents[1] / "ftarm"

#: Functions still above the limit, with their complexity when they were listed. This list
#: must only shrink: never add an entry or raise a value. Split a function, then delete its
#: entry (the test fails while a listed function is back at or below the limit, so that the
#: list stays honest), or lower its value when it shrinks but is still above the limit.
ALLOWED: dict[str, int] = {}


def _blocks(blocks: Sequence[Any], prefix: str = "") -> Iterator[tuple[str, int]]:
    """``(qualified name, complexity)`` of every function, method and closure in radon's
    blocks (``Class.method``, ``function.closure``)."""
    for block in blocks:
        if hasattr(block, "methods"):  # a class: its own figure sums its methods
            yield from _blocks(block.methods, prefix)
            yield from _blocks(block.inner_classes, prefix)
            continue
        name = prefix + block.fullname
        yield name, block.complexity
        yield from _blocks(block.closures, f"{name}.")


def measure(root: Path = PACKAGE) -> dict[str, int]:
    """The complexity of every function under ``root``, keyed ``ftarm/path.py:qualname``
    (the largest, for a name defined twice in one file)."""
    out: dict[str, int] = {}
    for path in sorted(root.rglob("*.py")):
        where = path.relative_to(root.parent).as_posix()
        for name, complexity in _blocks(cc_visit(path.read_text(encoding="utf-8"))):
            key = f"{where}:{name}"
            out[key] = max(complexity, out.get(key, 0))
    return out


@pytest.fixture(scope="module")
def measured() -> dict[str, int]:
    return measure()


def test_the_measure_sees_functions_methods_and_closures(tmp_path: Path) -> None:
    branches = "\n".join(f"    if x == {i}:\n        x += 1" for i in range(3))
    source = (
        f"def top(x):\n{branches}\n"
        "    def inner(y):\n        return 1 if y else 2\n"
        "    return x\n"
        "class Shape:\n    def area(self, x):\n        return x or 0\n"
    )
    (tmp_path / "ftarm").mkdir()
    (tmp_path / "ftarm" / "mod.py").write_text(source)
    assert measure(tmp_path / "ftarm") == {
        "ftarm/mod.py:top": 4,
        "ftarm/mod.py:top.inner": 2,
        "ftarm/mod.py:Shape.area": 2,
    }


def test_the_package_is_measured(measured: dict[str, int]) -> None:
    assert len(measured) > 500
    assert "ftarm/synthesis/builder.py:synthesize" in measured
    assert "ftarm/cell/collision.py:CollisionModel.__init__" in measured


def test_no_function_is_above_the_limit(measured: dict[str, int]) -> None:
    offenders = {
        name: value for name, value in measured.items() if value > LIMIT and name not in ALLOWED
    }
    listing = "\n".join(f"  {name}: {value}" for name, value in sorted(offenders.items()))
    assert not offenders, (
        f"cyclomatic complexity above {LIMIT} (split these into small named helpers):\n{listing}"
    )


def test_the_allow_list_only_shrinks(measured: dict[str, int]) -> None:
    grown = {
        name: (measured[name], allowed)
        for name, allowed in ALLOWED.items()
        if name in measured and measured[name] > allowed
    }
    stale = {
        name: measured.get(name)
        for name in ALLOWED
        if name not in measured or measured[name] <= LIMIT
    }
    lines = [f"  {name}: {now}, listed at {was}" for name, (now, was) in sorted(grown.items())]
    lines += [
        f"  {name}: {'gone' if now is None else now}; delete it from ALLOWED"
        for name, now in sorted(stale.items())
    ]
    assert not grown and not stale, "ALLOWED in tests/test_complexity.py is out of date:\n" + (
        "\n".join(lines)
    )
