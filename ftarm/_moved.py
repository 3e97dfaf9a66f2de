"""Old import paths: the modules that moved into packages, still importable by their old names.

``import ftarm.givens`` gives the module ``ftarm.designs.givens`` itself (one module object under
two names, so a patch of one is a patch of the other). The old paths are kept for one release;
new code imports the new ones. Modules whose old name is now a package's (``ftarm.arm``,
``ftarm.measures``, ...) need no entry: the package gives their names.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
from types import ModuleType

#: Old module path -> new module path.
MOVED: dict[str, str] = {
    "ftarm._kernels.reach": "ftarm._kernels.tips",
    "ftarm.files": "ftarm.io.files",
    "ftarm.tables": "ftarm.io.tables",
    "ftarm.report": "ftarm.io.report",
    "ftarm.gradients": "ftarm.measures.gradients",
    "ftarm.maxmin": "ftarm.measures.maxmin",
    "ftarm.kinematics": "ftarm.measures.kinematics",
    "ftarm.givens": "ftarm.designs.givens",
    "ftarm.two_failures": "ftarm.designs.two_failures",
    "ftarm.nearest": "ftarm.designs.nearest",
    "ftarm.paper": "ftarm.designs.paper",
    "ftarm.sources": "ftarm.description.sources",
    "ftarm.urdf": "ftarm.description.urdf",
    "ftarm.meshes": "ftarm.description.meshes",
    "ftarm.srdf": "ftarm.description.srdf",
    "ftarm.xacro_expressions": "ftarm.description.xacro_expressions",
    "ftarm.model": "ftarm.arm.model",
    "ftarm.tasks": "ftarm.arm.tasks",
    "ftarm.ik": "ftarm.arm.ik",
    "ftarm.sampling": "ftarm.arm.sampling",
    "ftarm.registry": "ftarm.arm.registry",
    "ftarm.portable": "ftarm.arm.portable",
    "ftarm.structure": "ftarm.arm.structure",
    "ftarm.collision": "ftarm.cell.collision",
    "ftarm.constraints": "ftarm.cell.constraints",
    "ftarm.optimize": "ftarm.search.optimize",
    "ftarm.objectives": "ftarm.search.objectives",
    "ftarm.dh": "ftarm.synthesis.dh",
    "ftarm.realisability": "ftarm.synthesis.realisability",
    "ftarm.arm_shape": "ftarm.synthesis.shape",
    "ftarm.arm_writer": "ftarm.synthesis.writer",
    "ftarm.compare": "ftarm.audit.compare",
    "ftarm.atlas": "ftarm.audit.atlas",
    "ftarm.plots": "ftarm.audit.figures",
    "ftarm.map_figure": "ftarm.workmap.figures",
    "ftarm.workmap.sampling": "ftarm.workmap.binning",
    "ftarm.reach": "ftarm.failure.reach",
    "ftarm.plan": "ftarm.failure.plan",
    "ftarm.lock": "ftarm.failure.lock",
    "ftarm.targets": "ftarm.failure.targets",
    "ftarm.reach_plots": "ftarm.failure.figures",
    "ftarm.reach_tables": "ftarm.failure.tables",
}


class _MovedFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds an old module path and loads it as the module at its new path."""

    def find_spec(
        self, fullname: str, path: object = None, target: object = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        return importlib.import_module(MOVED[spec.name])

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run: the module at the new path is already loaded."""


def install() -> None:
    """Let the old module paths import (once per process)."""
    if not any(isinstance(finder, _MovedFinder) for finder in sys.meta_path):
        sys.meta_path.append(_MovedFinder())
