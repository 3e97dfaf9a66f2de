"""The package layout: a small top level, layers that import only downwards, no private name
crossing a package, the public API in one table, and the old import paths still working.

The layers, lowest first (docs/development.md explains them). A module may import from its own
package and from lower layers, never from a higher one; ``ftarm/__init__.py`` (the public API)
and ``ftarm/__main__.py`` stand above everything.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

import ftarm

PACKAGE = Path(ftarm.__file__).resolve().parent

LAYERS: tuple[tuple[str, ...], ...] = (
    ("_version", "exceptions", "defaults", "checks", "_threads", "native", "_moved"),
    ("_kernels",),
    ("executor",),
    ("io",),
    ("measures",),
    ("designs",),
    ("description",),
    ("arm",),
    ("cell",),
    ("search",),
    ("synthesis", "audit", "workmap", "failure"),
    ("integrations",),
    ("viewer",),
    ("cli",),
)

#: The most plain modules (and files) the top of ``ftarm/`` may hold besides packages.
MAX_TOP_LEVEL = 12


def _unit(module: str) -> str:
    """The top-level unit of a dotted module name: ``ftarm.arm.ik`` -> ``arm``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _layer(unit: str) -> int:
    for level, units in enumerate(LAYERS):
        if unit in units:
            return level
    raise AssertionError(f"ftarm.{unit} is in no layer of tests/test_layout.py: add it")


def _modules() -> list[tuple[str, Path]]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found.append((".".join(parts), path))
    return found


def _imports(path: Path) -> list[tuple[str, str | None, int]]:
    """(module, imported name or None, line) of every ftarm import in a file."""
    found: list[tuple[str, str | None, int]] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "ftarm" or node.module.startswith("ftarm."):
                found += [(node.module, alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.Import):
            found += [
                (a.name, None, node.lineno) for a in node.names if a.name.startswith("ftarm.")
            ]
    return found


def test_the_top_level_is_small() -> None:
    plain = [p.name for p in PACKAGE.iterdir() if not (p.is_dir() and (p / "__init__.py").exists())]
    plain = [name for name in plain if name != "__pycache__" and name != "robots"]
    assert len(plain) <= MAX_TOP_LEVEL, sorted(plain)


def test_every_unit_has_a_layer() -> None:
    for module, _ in _modules():
        if module not in ("ftarm", "ftarm.__main__"):
            _layer(_unit(module))


def test_no_module_imports_from_a_higher_layer() -> None:
    upward = []
    for module, path in _modules():
        if module in ("ftarm", "ftarm.__main__"):
            continue
        own = _unit(module)
        for target, name, line in _imports(path):
            if target == "ftarm":  # `from ftarm import viewer`: the package named
                assert name is not None and (PACKAGE / name).is_dir(), (
                    f"{path}:{line}: `from ftarm import {name}` inside the package imports the "
                    "public API; import from the module that defines it"
                )
            unit = _unit(target) or (name or "")
            if unit and unit != own and _layer(unit) > _layer(own):
                upward.append(f"{path.relative_to(PACKAGE.parent)}:{line} imports {target}")
    assert not upward, "imports from a higher layer:\n" + "\n".join(upward)


def test_no_private_name_crosses_a_package() -> None:
    crossing = []
    for module, path in _modules():
        own = _unit(module)
        for target, name, line in _imports(path):
            if name is None or not name.startswith("_") or name.startswith("__"):
                continue
            if _unit(target) != own:
                where = f"{path.relative_to(PACKAGE.parent)}:{line}"
                crossing.append(f"{where} imports {name} from {target}")
    assert not crossing, "private names imported from another package:\n" + "\n".join(crossing)


def test_the_public_api_is_one_table() -> None:
    """``__all__`` is the lazy table, the exception bases and the version: nothing by hand."""
    from ftarm import exceptions

    errors = {name for name in vars(ftarm) if isinstance(getattr(ftarm, name, None), type)}
    errors &= {name for name, value in vars(exceptions).items() if isinstance(value, type)}
    expected = set(ftarm._LAZY) | errors | {"__version__"}
    assert set(ftarm.__all__) == expected
    assert ftarm.__all__ == sorted(ftarm.__all__, key=lambda s: (not s.isupper(), s))
    for name in ftarm._LAZY:
        assert getattr(ftarm, name) is getattr(importlib.import_module(ftarm._LAZY[name]), name)


@pytest.mark.parametrize("old", sorted(importlib.import_module("ftarm._moved").MOVED))
def test_old_module_paths_import_the_moved_module(old: str) -> None:
    from ftarm._moved import MOVED

    assert importlib.import_module(old) is importlib.import_module(MOVED[old])


@pytest.mark.parametrize(
    ("old", "names"),
    [
        ("ftarm.measures", ("fault_tolerance", "FaultTolerance", "ideal_worst_case")),
        ("ftarm.arm", ("Arm", "load_arm", "LIMIT_TOL")),
        ("ftarm.cell", ("Cell", "load_cell")),
        ("ftarm.audit", ("audit_pose", "audit_trajectory", "audit_workspace", "PoseAudit")),
        ("ftarm.synthesis", ("synthesize", "SynthesizedArm")),
    ],
)
def test_modules_that_became_packages_still_give_their_names(
    old: str, names: tuple[str, ...]
) -> None:
    module = importlib.import_module(old)
    for name in names:
        assert callable(getattr(module, name)) or getattr(module, name) is not None
    with pytest.raises(AttributeError, match="no attribute"):
        _ = module.no_such_name
