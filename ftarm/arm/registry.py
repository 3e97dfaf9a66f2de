"""The registry of arms: one small TOML file per arm in the project's ``robots/`` folder.

An entry names the URDF (from ``example-robot-data``'s installed share folder or from
``robots/`` itself), the tip frame, the arm's joints, the values every other joint is locked
at, named poses, the default task and characteristic length. ``robots/README.md`` documents
the fields. Nothing here touches the network: example-robot-data's folder is found from the
installed distribution's own file list.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ftarm.exceptions import ModelError, RobotNotFoundError, suggest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_ERD_SHARE = ("cmeel.prefix", "share", "example-robot-data", "robots")


@dataclass(frozen=True)
class RobotSpec:
    """One registry entry.

    Attributes:
        name: Registry name (the TOML file's stem).
        description: One line for listings.
        origin: Where the model comes from, and its licence.
        source: ``"example-robot-data"`` or ``"ftarm"``.
        urdf: Absolute path of the URDF file.
        package_dirs: Folders that resolve ``package://`` mesh URIs.
        tip: Tip frame name.
        joints: The arm's joints, root to tip.
        fixed: Values [rad or m] of every other movable joint (the ``[fixed]`` table).
        task: Default task space name.
        length: Default characteristic length [m].
        poses: Named poses, one value per arm joint [rad or m].
        srdf: The SRDF whose disabled pairs are not tested for self-collision, or ``None``
            (then MoveIt's rule is used, see :mod:`ftarm.description.srdf`).
        cell: The default cell: the ``[cell]`` table, in the format of a cell file
            (:mod:`ftarm.cell.obstacles`), in the base frame; ``None`` when the file has no
            ``[cell]`` table (the arm then stands on the default floor).
        file: The TOML file the entry was read from.
        tool: The tool on the tip, ``[x, y, z(, roll, pitch, yaw)]`` [m, rad] in the tip
            frame, or ``None`` (see :meth:`ftarm.Arm.with_tool`).
    """

    name: str
    description: str
    origin: str
    source: str
    urdf: Path
    package_dirs: tuple[Path, ...]
    tip: str
    joints: tuple[str, ...]
    fixed: Mapping[str, float]
    task: str
    length: float
    poses: Mapping[str, tuple[float, ...]]
    srdf: Path | None = None
    cell: Mapping[str, Any] | None = None
    file: Path | None = None
    tool: tuple[float, ...] | None = None


def robots_dir() -> Path:
    """The folder of registry files: ``ftarm/robots`` in a wheel, ``robots/`` in a checkout."""
    package = Path(__file__).resolve().parents[1]
    packaged = package / "robots"
    if packaged.is_dir():
        return packaged
    return package.parent / "robots"


@functools.lru_cache(maxsize=1)
def example_robot_data_dir() -> Path:
    """The ``robots`` folder of the installed ``example-robot-data`` distribution.

    Raises:
        ModelError: if the distribution is not installed or ships no ``robots`` folder.
    """
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise ModelError(
            "example-robot-data is not installed; run 'pip install example-robot-data'"
        ) from None
    folder = Path(str(dist.locate_file(Path(*_ERD_SHARE))))
    if not folder.is_dir():
        for file in dist.files or ():
            parts = Path(str(file)).parts
            if "example-robot-data" in parts and "robots" in parts:
                cut = parts.index("robots") + 1
                folder = Path(str(dist.locate_file(Path(*parts[:cut]))))
                break
    if not folder.is_dir():
        raise ModelError(
            f"example-robot-data is installed but has no robots folder at {folder}; "
            "reinstall it with 'pip install --force-reinstall example-robot-data'"
        )
    return folder


def _spec_from_toml(path: Path) -> RobotSpec:
    try:
        raw: dict[str, Any] = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ModelError(f"cannot read the registry file {path}: {exc}") from None
    try:
        source = raw["source"]
        if source == "example-robot-data":
            base = example_robot_data_dir()
            # Mesh URIs read package://example-robot-data/robots/..., resolved from share/.
            package_dirs: tuple[Path, ...] = (base.parent.parent,)
        elif source == "ftarm":
            base = path.parent
            package_dirs = (base,)
        else:
            raise ModelError(f"{path}: source must be 'example-robot-data' or 'ftarm'")
        joints = tuple(raw["joints"])
        poses = {k: tuple(float(x) for x in v) for k, v in raw.get("poses", {}).items()}
        return RobotSpec(
            name=raw["name"],
            description=raw["description"],
            origin=raw["origin"],
            source=source,
            urdf=(base / raw["urdf"]).resolve(),
            package_dirs=package_dirs,
            tip=raw["tip"],
            joints=joints,
            # "[locked]" is the table's old name (ftarm 0.1 registry files)
            fixed=MappingProxyType(
                {k: float(v) for k, v in raw.get("fixed", raw.get("locked", {})).items()}
            ),
            task=raw["task"],
            length=float(raw["length"]),
            poses=MappingProxyType(poses),
            srdf=(base / raw["srdf"]).resolve() if "srdf" in raw else None,
            cell=MappingProxyType(dict(raw["cell"])) if "cell" in raw else None,
            file=path.resolve(),
            tool=tuple(float(v) for v in raw["tool"]) if "tool" in raw else None,
        )
    except KeyError as exc:
        raise ModelError(f"{path}: missing field {exc.args[0]!r}") from None
    except (TypeError, ValueError):
        raise ModelError(f"{path}: tool must be [x, y, z] or [x, y, z, roll, pitch, yaw]") from None


@functools.lru_cache(maxsize=1)
def registry() -> Mapping[str, RobotSpec]:
    """All registry entries by name, sorted by name (read-only: it is shared)."""
    specs = [_spec_from_toml(p) for p in sorted(robots_dir().glob("*.toml"))]
    return MappingProxyType({s.name: s for s in sorted(specs, key=lambda s: s.name)})


def robot_names() -> tuple[str, ...]:
    """The registry's robot names, sorted."""
    return tuple(registry())


def get_spec(name: str) -> RobotSpec:
    """Look up a registry entry.

    Raises:
        RobotNotFoundError: with the close names and the valid choices.
    """
    entries = registry()
    if name not in entries:
        raise RobotNotFoundError(
            f"unknown robot {name!r}; {suggest(name, entries, limit=30)}; "
            "or give a URDF file path (see 'ftarm robots')"
        )
    return entries[name]


def own_entry(arm: Any) -> RobotSpec | None:
    """The registry entry an arm comes from, on its own URDF; ``None`` for any other arm.

    This is the one rule of "a registry arm": the arm bears a registry name and was built from
    that entry's URDF file. An arm loaded from another file (even one bearing a registry name)
    or given as a Pinocchio model is not one, so it does not take the entry's SRDF, cell or
    installed meshes.

    Args:
        arm: An :class:`~ftarm.arm.arm.Arm` or its :class:`~ftarm.arm.model.ArmModel`
            (anything with ``name`` and ``urdf``, or a ``kin`` holding them).
    """
    kin = getattr(arm, "kin", arm)
    spec = registry().get(kin.name)
    if spec is None or kin.urdf is None or spec.urdf != Path(kin.urdf).resolve():
        return None
    return spec


def spec_beside(path: Path) -> RobotSpec | None:
    """The registry-format entry of a file outside the registry, or None.

    ``path`` is either such a TOML file (e.g. the ``arm.toml`` that ``ftarm synthesize``
    writes) or a URDF with a TOML of the same stem beside it that names this URDF; the URDF
    then loads with that entry's tip, joints, task, length and named poses as defaults, and
    its collision checks take the entry's ``srdf`` and ``[cell]``.

    Raises:
        ModelError: if ``path`` is a TOML file that is not a valid entry.
    """
    if path.suffix == ".toml":
        return _spec_from_toml(path)
    beside = path.with_suffix(".toml")
    if not beside.is_file():
        return None
    try:
        spec = _spec_from_toml(beside)
    except ModelError:
        return None
    return spec if spec.urdf == path.resolve() else None
