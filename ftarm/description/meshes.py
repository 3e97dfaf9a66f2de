"""Mesh files a robot description names: found only inside the folders the user gave.

A URDF's ``<mesh filename="...">`` may be a ``package://`` URI, a ``file://`` URI, an
absolute path or a path relative to the URDF's folder, and the exported HTML page of
``ftarm show`` embeds every mesh file verbatim (and a Collada mesh's texture images), in a
page people share. So ftarm resolves each mesh itself, before Pinocchio reads a byte: inside
the description's folder or a package folder (the registry's, or those on
``ROS_PACKAGE_PATH``, which Pinocchio searches too), after following every symbolic link,
and refuses one line for any that lands elsewhere (``/etc/...``, ``package://../../``, a
link pointing out), that does not exist, or is not a regular file. Pinocchio then gets the
description with every mesh as the absolute path ftarm checked, and what its mesh loader
prints is told in one line (:mod:`ftarm.native`).
"""

from __future__ import annotations

import contextlib
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import unquote

from ftarm.description.packages import PackageResolver, PackageSearch, inside
from ftarm.exceptions import ModelError, PackageNotFoundError
from ftarm.io.files import read_input
from ftarm.native import captured_output, native_problem

#: Largest mesh file ftarm lets Pinocchio load [bytes].
MAX_MESH_BYTES = 512 * 2**20

#: URI schemes a URDF mesh may use.
SCHEMES = ("package://", "file://")


def _ros_dirs() -> list[Path]:
    return [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]


def mesh_roots(
    base: Path, package_dirs: Sequence[Path], packages: PackageResolver | None = None
) -> tuple[Path, ...]:
    """The folders meshes may come from: ``base``, the package folders, ``ROS_PACKAGE_PATH``,
    and the roots of ``packages`` (:meth:`PackageResolver.roots`).

    Returns:
        Each folder with its symbolic links resolved.
    """
    roots: list[Path] = []
    extra = packages.roots() if packages is not None else ()
    for folder in (base, *package_dirs, *_ros_dirs(), *extra):
        real = Path(os.path.realpath(folder))
        if real not in roots:
            roots.append(real)
    return tuple(roots)


_inside = inside


def _where(roots: Sequence[Path]) -> str:
    shown = ", ".join(str(r) for r in roots[:4]) + (", ..." if len(roots) > 4 else "")
    return f"the description's folder and the package folders ({shown})"


def _package_file(rest: str, packages: PackageResolver | None) -> Path | None:
    """``package://NAME/REST`` from the resolver, or ``None`` when it finds no package."""
    name, _, relative = rest.partition("/")
    if packages is None:
        return None
    try:
        return packages.find(name, relative) / relative
    except PackageNotFoundError:
        return None


def _package_path(
    uri: str,
    base: Path,
    package_dirs: Sequence[Path],
    owner: str,
    packages: PackageResolver | None,
) -> Path:
    """The file of a ``package://`` URI: in ``package_dirs``, ``ROS_PACKAGE_PATH``, then
    from ``packages``; not yet checked to be inside the roots."""
    rest = unquote(uri.removeprefix("package://"))
    candidates = [Path(d) / rest for d in (*package_dirs, *_ros_dirs())]
    found = next((c for c in candidates if c.exists()), None) or _package_file(rest, packages)
    if found is not None:
        return found
    roots = mesh_roots(base, package_dirs, packages)
    # Outside the folders or missing: say which, the first candidate decides.
    first = Path(os.path.realpath(candidates[0])) if candidates else Path(rest)
    if candidates and not _inside(first, roots):
        raise ModelError(
            f"the mesh {uri!r} of {owner} is outside {_where(roots)}; ftarm reads "
            "meshes only there (the exported page would embed it): move it inside, or name "
            "a folder that holds it in `package_dirs`",
            parameter="package_dirs",
        )
    name = rest.partition("/")[0]
    raise PackageNotFoundError(
        f"the mesh {uri!r} of {owner} is in no package folder ({_where(roots)}); "
        f"check the package name and the path, or give the folder of package {name!r} as "
        f"`packages` {name}=DIR (or a folder holding it in `package_dirs`, ROS_PACKAGE_PATH or "
        f"AMENT_PREFIX_PATH){_visual_hint(owner)}",
        parameter="packages",
    )


def _visual_hint(owner: str) -> str:
    """What a missing visual mesh blocks: only the commands that draw."""
    if not owner.startswith("the visual"):
        return ""
    return (
        "; only drawing (ftarm show, the 3-D scenes) reads visual meshes, the other commands "
        "load the collision meshes alone"
    )


def resolve_mesh(
    uri: str,
    *,
    base: Path,
    package_dirs: Sequence[Path],
    owner: str,
    packages: PackageResolver | None = None,
) -> Path:
    """The file a mesh URI names, checked to be inside :func:`mesh_roots`.

    Args:
        uri: The ``filename`` of a ``<mesh>``.
        base: The description's folder (relative paths start there).
        package_dirs: Folders that hold the packages of ``package://NAME/...``.
        owner: What has the mesh, for messages (``"the visual of link 'base'"``).
        packages: The resolver of :mod:`ftarm.description.packages`, tried after
            ``package_dirs``; ``None`` for those folders only.

    Returns:
        The mesh file, absolute, its links resolved.

    Raises:
        ModelError: for a URI outside the folders, a scheme ftarm does not read, or a mesh
            that does not exist or is not a regular file.
    """
    if uri.startswith("package://"):
        path = _package_path(uri, base, package_dirs, owner, packages)
    elif "://" in uri and not uri.startswith("file://"):
        scheme = uri.split("://", 1)[0]
        raise ModelError(
            f"the mesh {uri!r} of {owner} uses {scheme}://; ftarm reads package://, file:// "
            "and file paths only"
        )
    else:
        path = Path(unquote(uri.removeprefix("file://")))
        if not path.is_absolute():
            path = base / path
    roots = mesh_roots(base, package_dirs, packages)
    real = Path(os.path.realpath(path))
    if not _inside(real, roots):
        raise ModelError(
            f"the mesh {uri!r} of {owner} is outside {_where(roots)}; ftarm reads meshes only "
            "there (the exported page would embed it): move it inside, or name a folder that "
            "holds it in `package_dirs`",
            parameter="package_dirs",
        )
    if not real.exists():
        missing = ModelError(
            f"the mesh {uri!r} of {owner} does not exist ({real}); check the path, or give the "
            f"folder that holds it in `packages` or `package_dirs`{_visual_hint(owner)}",
            parameter="packages",
        )
        missing.related_parameters = ("package_dirs",)
        raise missing
    if not real.is_file():
        raise ModelError(f"the mesh {uri!r} of {owner} is not a regular file ({real})")
    return real


def _check_textures(mesh: Path, roots: Sequence[Path], owner: str) -> None:
    """A Collada mesh's texture images, which the exported page embeds too, stay inside."""
    data = read_input(mesh, "mesh", max_bytes=MAX_MESH_BYTES, error=ModelError)
    if b"<!DOCTYPE" in data.upper() or b"<!ENTITY" in data.upper():
        raise ModelError(f"the mesh {mesh} of {owner} declares a DOCTYPE or entities; refused")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ModelError(f"the mesh {mesh} of {owner} is not a Collada file ({exc})") from None
    for library in (e for e in root.iter() if e.tag.endswith("library_images")):
        for image in (e for e in library.iter() if e.tag.endswith("init_from") and e.text):
            text = (image.text or "").strip()
            path = Path(text) if Path(text).is_absolute() else mesh.parent / text
            real = Path(os.path.realpath(path))
            if not _inside(real, roots):
                raise ModelError(
                    f"the texture {text!r} of the mesh {mesh.name} ({owner}) is outside "
                    f"{_where(roots)}; ftarm reads textures only there: move it inside"
                )
            if not real.is_file():
                raise ModelError(
                    f"the texture {text!r} of the mesh {mesh.name} ({owner}) does not exist"
                )


def checked_urdf(
    xml: str,
    *,
    base: Path,
    package_dirs: Sequence[Path],
    packages: PackageResolver | None = None,
    kind: str | None = None,
) -> str:
    """URDF text with every visual and collision mesh resolved and checked.

    Args:
        xml: The URDF text.
        base: The URDF's folder.
        package_dirs: Folders of ``package://`` URIs.
        packages: Where the packages of ``package://`` URIs are.
        kind: ``"visual"`` or ``"collision"``: only those meshes are checked, and the other
            kind's elements are dropped (a collision model needs no visual mesh, so a
            description shipped without its visual meshes still loads its collisions);
            ``None``: both.

    Returns:
        The same robot, each ``<mesh filename>`` replaced by the absolute path ftarm checked.

    Raises:
        ModelError: see :func:`resolve_mesh`; also for a Collada texture outside the folders.
    """
    root = ET.fromstring(xml)
    if kind is not None:
        other = "collision" if kind == "visual" else "visual"
        for link in root.findall("link"):
            for element in link.findall(other):
                link.remove(element)
    for owner, mesh in _meshes(root):
        uri = mesh.get("filename")
        if not uri:
            raise ModelError(f"a <mesh> of {owner} has no filename")
        path = resolve_mesh(
            uri, base=base, package_dirs=package_dirs, owner=owner, packages=packages
        )
        if path.suffix.lower() == ".dae":
            _check_textures(path, mesh_roots(base, package_dirs, packages), owner)
        mesh.set("filename", str(path))
    return ET.tostring(root, encoding="unicode")


def _meshes(root: ET.Element) -> Iterator[tuple[str, ET.Element]]:
    """Each visual and collision ``<mesh>`` of a URDF, with its owner for messages."""
    for link in root.findall("link"):
        for kind in ("visual", "collision"):
            for element in link.findall(kind):
                for mesh in element.iter("mesh"):
                    yield f"the {kind} of link {link.get('name')!r}", mesh


def absolute_meshes(
    xml: str,
    *,
    base: Path,
    package_dirs: Sequence[Path],
    packages: PackageSearch | None = None,
) -> str:
    """URDF text whose mesh files load from any folder: each mesh that :func:`resolve_mesh`
    finds becomes the absolute path it found; one it refuses or does not find is kept as
    it was (loading the meshes reports it, as it would from the source).

    Args:
        xml: The URDF text.
        base: The URDF's folder.
        package_dirs: Folders of ``package://`` URIs.
        packages: Where the description's ROS packages are.
    """
    root = ET.fromstring(xml)
    resolver = PackageResolver(packages) if packages is not None else None
    for owner, mesh in _meshes(root):
        uri = mesh.get("filename") or ""
        with contextlib.suppress(ModelError):
            path = resolve_mesh(
                uri, base=base, package_dirs=package_dirs, owner=owner, packages=resolver
            )
            mesh.set("filename", str(path))
    return ET.tostring(root, encoding="unicode")


def build_geometry(
    full_model: Any,
    xml: str,
    kind: Any,
    *,
    base: Path,
    package_dirs: Sequence[Path],
    label: str,
    packages: PackageSearch | None = None,
) -> Any:
    """The ``pin.GeometryModel`` of a URDF's visual or collision meshes, checked first.

    Args:
        full_model: The whole robot's Pinocchio model.
        xml: The URDF text.
        kind: ``pin.GeometryType.VISUAL`` or ``COLLISION``.
        base: The URDF's folder.
        package_dirs: Folders of ``package://`` URIs.
        label: How messages name the description.
        packages: Where the packages of ``package://`` URIs are (after ``package_dirs``).

    Raises:
        ModelError: for a mesh outside the folders (see :func:`checked_urdf`), or one that
            Pinocchio's mesh loader cannot read (not a mesh), in one line.
    """
    import pinocchio as pin

    resolver = PackageResolver(packages) if packages is not None else None
    which = "collision" if kind == pin.GeometryType.COLLISION else "visual"
    checked = checked_urdf(xml, base=base, package_dirs=package_dirs, packages=resolver, kind=which)
    failure: Exception | None = None
    with captured_output() as captured:
        try:
            geometry = pin.buildGeomFromUrdfString(full_model, checked, kind, package_dirs=[])
        except Exception as exc:  # Pinocchio's RuntimeError/ValueError, with coal's text
            failure = exc
    if failure is None:
        return geometry
    problem = native_problem(f"{failure}\n{captured.text}", type(failure).__name__)
    raise ModelError(f"Pinocchio cannot load the meshes of {label}: {problem}")


def _check_mjcf_references(file: Path, root: ET.Element) -> None:
    """No ``<include>`` (Pinocchio's parser drops it), and every geom's mesh defined.

    Raises:
        ModelError: for an ``<include>`` or a geom naming a mesh no ``<asset>`` defines.
    """
    include = root.find(".//include")
    if include is not None:
        raise ModelError(
            f"{file.name} includes {include.get('file')!r}; Pinocchio's MJCF parser would drop "
            "the included part without a word (a wrong arm), so ftarm refuses MJCF <include>: "
            "merge the file into the description"
        )
    meshes = {
        m.get("name") or Path(str(m.get("file", ""))).stem for m in root.iter("mesh") if m.attrib
    }
    for body in root.iter("worldbody"):
        for geom in body.iter("geom"):
            name = geom.get("mesh")
            if name is not None and name not in meshes:
                raise ModelError(
                    f"the geom {geom.get('name') or '(unnamed)'!r} of {file.name} names mesh "
                    f"{name!r}, which no <mesh> of its <asset> defines; define it or fix the name"
                )


def check_mjcf_assets(file: Path, data: bytes) -> None:
    """The mesh and texture files of an MJCF description stay inside its folder; every mesh
    a geom names is defined, and nothing is included (:func:`_check_mjcf_references`).

    Raises:
        ModelError: for an asset file outside the MJCF's folder (after its links), an
            ``<include>``, or a geom naming an undefined mesh.
    """
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ModelError(f"{file} is not well-formed XML ({exc}); fix the file") from None
    _check_mjcf_references(file, root)
    base = file.resolve().parent
    roots = mesh_roots(base, ())
    compiler = root.find("compiler")
    dirs = {
        tag: (compiler.get(f"{tag}dir") if compiler is not None else None) or ""
        for tag in ("mesh", "texture")
    }
    if compiler is not None and compiler.get("assetdir"):
        dirs = {k: v or str(compiler.get("assetdir")) for k, v in dirs.items()}
    for element in root.iter():
        if element.tag not in ("mesh", "texture", "hfield", "skin") or not element.get("file"):
            continue
        folder = base / dirs.get(element.tag, "")
        path = Path(str(element.get("file")))
        real = Path(os.path.realpath(path if path.is_absolute() else folder / path))
        if not _inside(real, roots):
            raise ModelError(
                f"the {element.tag} file {element.get('file')!r} of {file.name} is outside its "
                f"folder {base}; ftarm reads asset files only there: move it inside"
            )
