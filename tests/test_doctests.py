"""The ``>>>`` examples in ftarm's docstrings run and print what they say (doctest).

Every module of the installed package is searched, so a new example is tested without being
listed here.
"""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

import ftarm

PACKAGE = Path(ftarm.__file__).resolve().parent


def _modules_with_examples() -> list[str]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if ">>> " in path.read_text(encoding="utf-8"):
            parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found.append(".".join(parts))
    return found


MODULES = _modules_with_examples()


def test_some_modules_have_examples() -> None:
    assert MODULES, "no docstring examples found: the search is broken"


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name: str) -> None:
    module = importlib.import_module(name)
    flags = doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS
    result = doctest.testmod(module, optionflags=flags, verbose=False)
    assert result.attempted > 0
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed"
