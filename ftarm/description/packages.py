"""ROS packages without ROS: the folder of ``package://NAME/...`` and ``$(find NAME)``.

One resolver serves both the mesh URIs of a URDF and xacro's ``$(find NAME)``. A package is
looked for, in this order:

1. the folders the caller named (``packages={"NAME": "DIR"}``, ``--package NAME=DIR``);
2. the roots the caller gave (``package_dirs``, ``--package-dir ROOT``): the root itself, its
   subfolders and theirs, each a package by its ``package.xml`` ``<name>`` or by its folder name;
3. the same under each folder of ``ROS_PACKAGE_PATH``;
4. ``<prefix>/share/NAME`` for each prefix of ``AMENT_PREFIX_PATH``;
5. a folder named ``NAME`` near the description: one of its folder's ancestors, or a direct
   child of one (a workspace's sibling package); never the home folder or above it, nor
   ``/`` or its children;
6. a renamed package (public collections rename them: rtb-data's ``kuka_kr6/`` holds the
   files of ``kuka_kr6_support``): the one folder near the description (the ancestors and
   their direct children) that holds the path the description asks for under ``NAME``; it is
   used, and a note says so.

Otherwise :class:`PackageNotFoundError` names the ``packages`` entry (``--package NAME=DIR``)
to add. The search
near the description is bounded (:data:`NEAR_LEVELS` ancestors, :data:`MAX_CHILDREN`
children each), and never reads a file other than ``package.xml``.

The folders found are also the only ones a description may read from
(:meth:`PackageResolver.roots`): its xacro includes, YAML files and meshes.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ftarm.exceptions import ModelError, PackageNotFoundError

#: How many ancestors of the description's folder the search near it climbs.
NEAR_LEVELS = 4

#: How many subfolders of one folder the search looks at, at most.
MAX_CHILDREN = 500

#: The largest ``package.xml`` ftarm reads for its ``<name>`` [bytes].
MAX_MANIFEST_BYTES = 256 * 2**10

_NAME = re.compile(rb"<name>\s*([^<\s]+)\s*</name>")


@dataclass(frozen=True)
class PackageSearch:
    """Where ftarm looks for ROS packages (the settings of :class:`PackageResolver`).

    Attributes:
        packages: ``(NAME, DIR)`` pairs: the folder of each package named.
        package_dirs: Folders that hold packages (a workspace's ``src``, a collection).
        near: The description's folder (for the ancestors named after a package), or
            ``None``.
    """

    packages: tuple[tuple[str, Path], ...] = ()
    package_dirs: tuple[Path, ...] = ()
    near: Path | None = None

    @classmethod
    def of(
        cls,
        packages: Mapping[str, str | os.PathLike[str]] | None = None,
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        near: str | os.PathLike[str] | None = None,
    ) -> PackageSearch:
        """The settings from a caller's mapping and folders.

        Raises:
            ModelError: for a name or folder that is not a folder (naming `packages` or
                `package_dirs`).
        """
        pairs = tuple(sorted((str(k), Path(v).absolute()) for k, v in (packages or {}).items()))
        for name, folder in pairs:
            if not name or "/" in name:
                raise ModelError(
                    f"`packages` has the package name {name!r}; give NAME=DIR with a plain name",
                    parameter="packages",
                )
            if not folder.is_dir():
                raise ModelError(
                    f"`packages` gives {name}={folder}, which is not a folder; check the path",
                    parameter="packages",
                )
        roots = tuple(Path(p).absolute() for p in (package_dirs or ()))
        for root in roots:
            if not root.is_dir():
                raise ModelError(
                    f"`package_dirs` has {root}, which is not a folder; check the path",
                    parameter="package_dirs",
                )
        return cls(pairs, roots, None if near is None else Path(near).absolute())


def _env_dirs(variable: str) -> list[Path]:
    return [Path(p) for p in os.environ.get(variable, "").split(os.pathsep) if p]


def _children(folder: Path) -> list[Path]:
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError:
        return []
    out = [Path(e.path) for e in entries[:MAX_CHILDREN] if not e.name.startswith(".")]
    return [p for p in out if p.is_dir()]


def manifest_name(folder: Path) -> str | None:
    """The ``<name>`` of the ``package.xml`` in ``folder``, or ``None`` without one."""
    manifest = folder / "package.xml"
    try:
        with open(manifest, "rb") as f:
            data = f.read(MAX_MANIFEST_BYTES)
    except OSError:
        return None
    match = _NAME.search(data)
    return match.group(1).decode("utf-8", "replace") if match else None


def _in_root(name: str, root: Path) -> Path | None:
    """The package ``name`` in ``root``: the root itself, a child, or a grandchild."""
    level = [root]
    for _ in range(3):
        for folder in level:
            if folder.name == name or manifest_name(folder) == name:
                return folder
        level = [c for f in level for c in _children(f)][:MAX_CHILDREN]
    return None


def _too_high(folder: Path) -> bool:
    """Whether ``folder`` is the home folder or above it, or ``/`` or one of its children:
    never a package found near a description (a description could otherwise name a path
    such as ``package://x/.ssh/id_rsa`` and make the home folder a package)."""
    try:
        home = Path.home()
    except RuntimeError:  # no HOME and no password entry: only the shallow rule
        return len(folder.parts) <= 2
    return len(folder.parts) <= 2 or folder == home or folder in home.parents


def _ancestors(near: Path) -> list[Path]:
    return [f for f in (near, *list(near.parents)[:NEAR_LEVELS]) if not _too_high(f)]


def _near(near: Path) -> Iterator[Path]:
    """The ancestors of ``near`` and their direct children, nearest first, each once."""
    seen: set[Path] = set()
    for ancestor in _ancestors(near):
        for folder in (ancestor, *_children(ancestor)):
            if folder not in seen:
                seen.add(folder)
                yield folder


def inside(path: Path, roots: Sequence[Path]) -> bool:
    """Whether ``path`` is one of ``roots`` or inside one (no links are resolved here)."""
    return any(path == root or root in path.parents for root in roots)


class PackageResolver:
    """Finds packages as :class:`PackageSearch` says, remembers them and the notes.

    Args:
        search: Where to look.

    Attributes:
        found: ``NAME -> folder`` of every package found so far.
        notes: One line per package found under another folder name.
    """

    def __init__(self, search: PackageSearch) -> None:
        self.search = search
        self.found: dict[str, Path] = {}
        self.notes: list[str] = []

    def find(self, name: str, relative: str = "") -> Path:
        """The folder of package ``name``.

        Args:
            name: The package name.
            relative: A path the description reads inside the package (``urdf/arm.xacro``),
                to recognise a renamed package folder; ``""`` if none is known.

        Raises:
            PackageNotFoundError: when no folder holds it, with the ``--package`` to add.
        """
        if name in self.found:
            return self.found[name]
        if name in ("", ".", "..") or "/" in name:
            raise PackageNotFoundError(f"{name!r} is not a ROS package name; check the URI")
        if any(part.startswith(".") for part in Path(relative).parts):
            relative = ""  # no climbing out, no hidden files: these tell no package
        folder = self._lookup(name) or self._renamed(name, relative.strip("/"))
        self.found[name] = folder
        return folder

    def _lookup(self, name: str) -> Path | None:
        given = dict(self.search.packages)
        if name in given:
            return given[name]
        for root in (*self.search.package_dirs, *_env_dirs("ROS_PACKAGE_PATH")):
            folder = _in_root(name, root)
            if folder is not None:
                return folder
        for prefix in _env_dirs("AMENT_PREFIX_PATH"):
            if (prefix / "share" / name).is_dir():
                return prefix / "share" / name
        if self.search.near is not None:
            return next((f for f in _near(self.search.near) if f.name == name), None)
        return None

    def _renamed(self, name: str, relative: str) -> Path:
        holders: list[Path] = []
        if relative and self.search.near is not None:
            for folder in _near(self.search.near):
                if (folder / relative).exists() and folder.resolve() not in holders:
                    holders.append(folder.resolve())
        if len(holders) == 1:
            self.notes.append(
                f"ROS package {name!r} is taken to be {holders[0]}, the one folder near the "
                f"description that holds {relative} (no folder has the package's name)"
            )
            return holders[0]
        if holders:
            where = f"{len(holders)} folders hold {relative} ({', '.join(map(str, holders[:3]))})"
        elif relative:
            where = f"no folder near the description holds {relative}"
        else:
            where = "no folder near the description has its name"
        example = holders[0] if holders else "DIR"
        raise PackageNotFoundError(
            f"ROS package {name!r} is not found ({where}); give its folder as `packages` "
            f"{name}={example} (or a folder holding it in `package_dirs`, ROS_PACKAGE_PATH or "
            "AMENT_PREFIX_PATH)",
            parameter="packages",
        )

    def roots(self) -> tuple[Path, ...]:
        """The folders a description may read from, their links resolved: its own folder,
        the packages named and found, the roots given, ``ROS_PACKAGE_PATH`` and each
        ``<prefix>/share`` of ``AMENT_PREFIX_PATH``."""
        folders = [
            *([self.search.near] if self.search.near is not None else []),
            *(folder for _, folder in self.search.packages),
            *self.found.values(),
            *self.search.package_dirs,
            *_env_dirs("ROS_PACKAGE_PATH"),
            *(prefix / "share" for prefix in _env_dirs("AMENT_PREFIX_PATH")),
        ]
        out: list[Path] = []
        for folder in folders:
            real = Path(os.path.realpath(folder))
            if real not in out:
                out.append(real)
        return tuple(out)
