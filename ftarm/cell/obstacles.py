"""The cell: the obstacles around an arm, read from a small TOML scene file.

A cell lists obstacles in the arm's base frame (the URDF's root link), in metres and radians::

    [[obstacle]]
    name = "table"          # optional; default "<type><number>"
    type = "plane"          # the half-space below a plane
    normal = [0, 0, 1]      # out of the obstacle, into free space (any length)
    position = [0, 0, 0]    # a point on the plane

    [[obstacle]]
    type = "box"
    size = [0.4, 0.6, 0.2]  # full edge lengths [m]
    position = [0.6, 0, 0.1]
    rpy = [0, 0, 0.3]       # roll, pitch, yaw [rad]

``sphere`` takes ``radius``; ``cylinder`` takes ``radius`` and ``length`` (along its own z);
``mesh`` takes ``file`` (STL, OBJ or DAE, relative to the cell file) and an optional ``scale``
(a number or three). Every obstacle takes ``position`` and ``rpy`` (default zero); a plane's
orientation is its ``normal``. Unknown keys, wrong types and unreadable meshes are errors
(:class:`~ftarm.exceptions.CellError`), never guesses.

Obstacles become coal shapes (:meth:`Obstacle.shape`), placed by :meth:`Obstacle.placement`;
:mod:`ftarm.cell.collision` adds them to the arm's geometry.
"""

from __future__ import annotations

import math
import os
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ftarm.defaults import DEFAULT_FLOOR_SOURCE
from ftarm.description.meshes import mesh_roots
from ftarm.description.packages import inside
from ftarm.exceptions import CellError, suggest
from ftarm.io.files import read_input

if TYPE_CHECKING:
    from ftarm.arm.registry import RobotSpec

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Largest coordinate, size or scale of an obstacle (a cell is metres around an arm; far
#: beyond this its distances overflow) [m].
MAX_EXTENT = 1e6

#: Largest cell file ftarm reads [bytes].
MAX_CELL_BYTES = 16 * 2**20

#: Obstacle types and the keys each takes besides ``name``, ``type``, ``position``, ``rpy``.
SHAPE_KEYS: dict[str, tuple[str, ...]] = {
    "plane": ("normal",),
    "box": ("size",),
    "sphere": ("radius",),
    "cylinder": ("radius", "length"),
    "mesh": ("file", "scale"),
}

_COMMON = ("name", "type", "position", "rpy")
_REQUIRED: dict[str, tuple[str, ...]] = {
    "plane": ("normal",),
    "box": ("size",),
    "sphere": ("radius",),
    "cylinder": ("radius", "length"),
    "mesh": ("file",),
}
_MESH_SUFFIXES = (".stl", ".obj", ".dae")


@dataclass(frozen=True)
class Obstacle:
    """One obstacle of a cell, in the arm's base frame.

    Attributes:
        name: Its name (unique in the cell).
        kind: ``plane``, ``box``, ``sphere``, ``cylinder`` or ``mesh``.
        position: Its origin [m] (for a plane, a point on it).
        rpy: Roll, pitch, yaw [rad] (unused for a plane).
        normal: A plane's unit normal, pointing into free space.
        size: A box's edge lengths [m].
        radius: A sphere's or cylinder's radius [m].
        length: A cylinder's length along its z axis [m].
        file: A mesh's file.
        scale: A mesh's scale per axis.
    """

    name: str
    kind: str
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    length: float = 0.0
    file: Path | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def placement(self) -> Any:
        """The obstacle's frame in the base frame (``pin.SE3``); identity for a plane."""
        if self.kind == "plane":
            return pin.SE3.Identity()
        return pin.SE3(pin.rpy.rpyToMatrix(*self.rpy), np.array(self.position))

    def shape(self) -> Any:
        """The coal shape in the obstacle's own frame (a plane: ``coal.Halfspace``).

        Raises:
            CellError: for a mesh file that cannot be read.
        """
        import coal

        if self.kind == "plane":
            # coal's half-space is {x : n.x <= d}, with n pointing out of it, as ours does.
            n = np.array(self.normal)
            return coal.Halfspace(n, float(n @ np.array(self.position)))
        if self.kind == "box":
            return coal.Box(*self.size)
        if self.kind == "sphere":
            return coal.Sphere(self.radius)
        if self.kind == "cylinder":
            return coal.Cylinder(self.radius, self.length)
        assert self.file is not None
        return _load_mesh(self.file, np.array(self.scale), self.name)

    def to_dict(self) -> dict[str, Any]:
        """JSON form: the keys of the cell file."""
        out: dict[str, Any] = {"name": self.name, "type": self.kind}
        out["position"] = list(self.position)
        if self.kind == "plane":
            out["normal"] = list(self.normal)
            return out
        out["rpy"] = list(self.rpy)
        if self.kind == "box":
            out["size"] = list(self.size)
        elif self.kind == "sphere":
            out["radius"] = self.radius
        elif self.kind == "cylinder":
            out.update(radius=self.radius, length=self.length)
        else:
            out.update(file=str(self.file), scale=list(self.scale))
        return out


@dataclass(frozen=True)
class Cell:
    """The obstacles around an arm.

    Attributes:
        obstacles: The obstacles, in file order.
        source: Where they came from: a file path, ``"<robot> default cell"`` or ``"none"``.
    """

    obstacles: tuple[Obstacle, ...] = field(default=())
    source: str = "none"

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``{"source": ..., "obstacles": [...]}``."""
        return {"source": self.source, "obstacles": [o.to_dict() for o in self.obstacles]}


#: The empty cell (``--no-cell``; ``Constraints(cell=NO_CELL)``).
NO_CELL = Cell()

#: The cell of an arm whose description names none (a URDF, a Pinocchio model, a TOML without
#: ``[cell]``): the plane through the base frame's origin, normal to gravity (the base frame's
#: z, as the registry arms' tables). Links fixed to the base are not tested against it.
DEFAULT_FLOOR = Cell((Obstacle(name="floor", kind="plane"),), DEFAULT_FLOOR_SOURCE)


def load_cell(path: str | os.PathLike[str]) -> Cell:
    """Read a cell file.

    Args:
        path: A TOML file with ``[[obstacle]]`` tables (see the module's docstring).

    Returns:
        The :class:`Cell`; every mesh in it has been read once to check it.

    Raises:
        CellError: for a missing or malformed file, unknown keys or types, bad values, or a
            mesh that cannot be read.
    """
    file = Path(path)
    data = read_input(file, "cell", max_bytes=MAX_CELL_BYTES, error=CellError)
    try:
        raw = tomllib.loads(data.decode("utf-8-sig"))  # a BOM, as a CSV input may have
    except UnicodeDecodeError:
        raise CellError(f"cell file {file} is not UTF-8 text", source=str(file)) from None
    except tomllib.TOMLDecodeError as exc:
        raise CellError(f"cell file {file} is not valid TOML: {exc}", source=str(file)) from None
    return cell_from_mapping(raw, source=str(file), base_dir=file.resolve().parent)


def cell_from_mapping(raw: Mapping[str, Any], *, source: str, base_dir: Path) -> Cell:
    """A cell from the parsed TOML of a cell file (or a registry entry's ``[cell]`` table).

    Args:
        raw: ``{"obstacle": [table, ...]}``.
        source: Where it came from, for messages and :attr:`Cell.source`.
        base_dir: The folder mesh paths are relative to.

    Raises:
        CellError: see :func:`load_cell`.
    """
    extra = [k for k in raw if k != "obstacle"]
    if extra:
        raise CellError(
            f"{source}: unknown key {extra[0]!r}; a cell file holds [[obstacle]] tables only",
            source=source,
        )
    tables = raw.get("obstacle", [])
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise CellError(f"{source}: 'obstacle' must be [[obstacle]] tables", source=source)
    obstacles: list[Obstacle] = []
    for number, table in enumerate(tables, start=1):
        obstacle = _obstacle(table, number, source, base_dir)
        if any(o.name == obstacle.name for o in obstacles):
            raise CellError(
                f"{source}: two obstacles are named {obstacle.name!r}; names must be unique",
                source=source,
                obstacle=obstacle.name,
            )
        obstacles.append(obstacle)
    for obstacle in obstacles:
        if obstacle.kind == "mesh":
            obstacle.shape()  # read it now: a bad mesh is an input error, before any work
    return Cell(tuple(obstacles), source)


def _obstacle(table: Mapping[str, Any], number: int, source: str, base_dir: Path) -> Obstacle:
    """One ``[[obstacle]]`` table as an :class:`Obstacle`.

    Args:
        table: The parsed table.
        number: Its place in the file (1 = first), for the default name.
        source: Where the cell came from, for messages.
        base_dir: The folder mesh paths are relative to.

    Raises:
        CellError: for an unknown type or key, a missing key, or a bad value.
    """
    label = str(table.get("name", f"obstacle {number}"))

    def fail(message: str) -> CellError:
        return CellError(f"{source}, obstacle {label!r}: {message}", source=source, obstacle=label)

    kind = _check_keys(table, fail)
    name = table.get("name", f"{kind}{number}")
    if not isinstance(name, str) or not name.strip():
        raise fail("name must be a non-empty string")
    values: dict[str, Any] = {
        "name": name,
        "kind": kind,
        "position": _vector(table.get("position", (0, 0, 0)), "position", fail),
        "rpy": _vector(table.get("rpy", (0, 0, 0)), "rpy", fail),
    }
    values.update(_shape_values(table, kind, base_dir, fail))
    return Obstacle(**values)


def _check_keys(table: Mapping[str, Any], fail: Callable[[str], CellError]) -> str:
    """The obstacle's type, once its keys are those of the type (every required one present).

    Raises:
        CellError: for an unknown type, an unknown or missing key, or a plane given ``rpy``.
    """
    kind = table.get("type")
    if not isinstance(kind, str) or kind not in SHAPE_KEYS:
        raise fail(f"type must be one of {', '.join(SHAPE_KEYS)}, got {kind!r}")
    allowed = (*_COMMON, *SHAPE_KEYS[kind])
    for key in table:
        if key not in allowed:
            raise fail(f"unknown key {key!r} for a {kind}; {suggest(key, allowed)}")
    for key in _REQUIRED[kind]:
        if key not in table:
            raise fail(f"a {kind} needs {key!r}")
    if kind == "plane" and "rpy" in table:
        raise fail("a plane is oriented by its 'normal', not 'rpy'")
    return str(kind)


def _shape_values(
    table: Mapping[str, Any], kind: str, base_dir: Path, fail: Callable[[str], CellError]
) -> dict[str, Any]:
    """The :class:`Obstacle` fields of the shape's own keys (``normal``, ``size``, ...).

    Raises:
        CellError: for a value of the wrong type, size or sign, or an unusable mesh file.
    """
    if kind == "plane":
        normal = np.array(_vector(table["normal"], "normal", fail, bound=None))
        biggest = float(np.max(np.abs(normal)))
        if biggest < 1e-12:
            raise fail("normal must not be zero")
        normal = normal / biggest  # scaled first: [0, 0, 1e200] has no finite norm
        return {"normal": tuple(float(v) for v in normal / np.linalg.norm(normal))}
    if kind == "box":
        return {"size": _vector(table["size"], "size", fail, positive=True)}
    if kind == "sphere":
        return {"radius": _positive(table["radius"], "radius", fail)}
    if kind == "cylinder":
        return {
            "radius": _positive(table["radius"], "radius", fail),
            "length": _positive(table["length"], "length", fail),
        }
    return _mesh_values(table, base_dir, fail)


def _mesh_values(table: Mapping[str, Any], base_dir: Path, fail: Any) -> dict[str, Any]:
    file = table["file"]
    if not isinstance(file, str) or not file:
        raise fail("file must be a path (STL, OBJ or DAE)")
    path = (base_dir / file).resolve()
    if path.suffix.lower() not in _MESH_SUFFIXES:
        raise fail(f"file {file!r} must be an STL, OBJ or DAE mesh")
    roots = mesh_roots(base_dir, ())
    if not inside(path, roots):
        raise fail(
            f"mesh file {file!r} ({path}) is outside the cell file's folder {roots[0]} (and the "
            "package folders); ftarm reads cell meshes only there (the exported page would "
            "embed it): move it inside"
        )
    if not path.is_file():
        raise fail(f"mesh file {path} does not exist")
    scale = table.get("scale", 1.0)
    if isinstance(scale, (int, float)) and not isinstance(scale, bool):
        scale = (scale, scale, scale)
    return {"file": path, "scale": _vector(scale, "scale", fail, positive=True)}


def _vector(
    value: Any, key: str, fail: Any, *, positive: bool = False, bound: float | None = MAX_EXTENT
) -> tuple[float, ...]:
    ok = (
        isinstance(value, Sequence)
        and not isinstance(value, str)
        and len(value) == 3
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        and all(math.isfinite(v) for v in value)
    )
    if not ok:
        raise fail(f"{key} must be three finite numbers, got {value!r}")
    if positive and min(value) <= 0:
        raise fail(f"{key} must be positive, got {value!r}")
    if bound is not None and max(abs(v) for v in value) > bound:
        raise fail(f"{key} must be within {bound:g} (m, rad or a scale) of zero, got {value!r}")
    return tuple(float(v) for v in value)


def _positive(value: Any, key: str, fail: Any) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value <= 0
        or value > MAX_EXTENT
    ):
        raise fail(f"{key} must be a positive number [m] of at most {MAX_EXTENT:g}, got {value!r}")
    return float(value)


def default_cell(robot: str) -> Cell:
    """The default cell of a registry arm (its mounting plane, or nothing for an arm without
    collision geometry), from the ``[cell]`` table of its registry file.

    Raises:
        RobotNotFoundError: for a name that is not in the registry.
        CellError: for a malformed ``[cell]`` table.
    """
    from ftarm.arm.registry import get_spec

    return entry_cell(get_spec(robot))


def entry_cell(spec: RobotSpec) -> Cell:
    """The default cell of a registry-format entry: its ``[cell]`` table (mesh paths relative
    to its TOML file), or :data:`DEFAULT_FLOOR` when it has none.

    Args:
        spec: A :class:`~ftarm.arm.registry.RobotSpec`, from the registry or a TOML file
            outside it (such as the ``arm.toml`` of ``ftarm synthesize``).

    Raises:
        CellError: for a malformed ``[cell]`` table.
    """
    from ftarm.arm.registry import registry, robots_dir

    if spec.cell is None:
        return DEFAULT_FLOOR
    if registry().get(spec.name) is spec:
        source, base = f"{spec.name} default cell", robots_dir()
    else:
        base = spec.file.parent if spec.file is not None else Path.cwd()
        source = f"{spec.file.name if spec.file is not None else spec.name} [cell]"
    return cell_from_mapping(spec.cell, source=source, base_dir=base)


_MESHES: dict[tuple[str, tuple[float, ...]], Any] = {}


def _load_mesh(path: Path, scale: NDArray[np.float64], name: str) -> Any:
    import coal

    key = (str(path), tuple(float(s) for s in scale))
    if key not in _MESHES:
        try:
            mesh = coal.MeshLoader().load(str(path), scale)
        except Exception as exc:  # coal raises RuntimeError/ValueError with assimp's text
            text = str(exc)
            found = re.search(r"message:\s*(.*?)\n(.*?)(\n|$)", text)
            detail = " ".join(f"{found.group(1)} {found.group(2)}".split()) if found else text
            detail = " ".join(detail.split())
            raise CellError(
                f"obstacle {name!r}: cannot read mesh {path}: {detail}", obstacle=name
            ) from None
        if mesh.num_tris == 0:
            raise CellError(f"obstacle {name!r}: mesh {path} has no triangles", obstacle=name)
        _MESHES[key] = mesh
    return _MESHES[key]


__all__ = [
    "DEFAULT_FLOOR",
    "DEFAULT_FLOOR_SOURCE",
    "NO_CELL",
    "SHAPE_KEYS",
    "Cell",
    "Obstacle",
    "cell_from_mapping",
    "default_cell",
    "entry_cell",
    "load_cell",
]
