"""Ways in: a robot description file turned into a whole robot's Pinocchio model.

- **URDF** (``.urdf`` and anything else): read safely by :mod:`ftarm.description.urdf`, then
  ``pin.buildModelFromXML``.
- **xacro** (``.xacro``, ``.urdf.xacro``): expanded by the ``xacro`` package with the caller's
  ``name:=value`` arguments, its expressions evaluated by ftarm's restricted evaluator
  (:mod:`ftarm.description.xacro_expressions`: a description never runs code), then checked and
  built as
  a URDF.
- **MJCF** (MuJoCo XML): built by Pinocchio's own MJCF parser; the root body is fixed to the
  world, as for URDFs.

A ``pin.Model`` the caller built needs none of this: see :meth:`ftarm.Arm.from_pinocchio`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import pinocchio as pin

from ftarm.description.meshes import check_mjcf_assets
from ftarm.description.packages import PackageResolver, PackageSearch
from ftarm.description.urdf import _DOCTYPE, MAX_URDF_BYTES, parse_urdf, read_urdf
from ftarm.description.xacro_expressions import recording_environment, restricted_xacro
from ftarm.exceptions import FtarmError, ModelError, PackageNotFoundError
from ftarm.io.files import read_input
from ftarm.native import captured_output, native_problem

#: Description formats :func:`read_description` accepts; ``"auto"`` goes by the suffix.
Format = Literal["auto", "urdf", "xacro", "mjcf"]

FORMATS: tuple[str, ...] = ("auto", "urdf", "xacro", "mjcf")

#: A ``package://NAME/PATH`` mesh URI in a URDF's text.
_PACKAGE_URI = re.compile(r"""filename=["']package://([^/"']+)/([^"']*)["']""")


@dataclass(frozen=True)
class RobotDescription:
    """A description file read into a whole robot's model.

    Attributes:
        path: The file.
        format: ``"urdf"``, ``"xacro"`` or ``"mjcf"``.
        full: The whole robot's Pinocchio model (fixed base).
        xml: The URDF text (xacro expanded), or ``None`` for MJCF.
        mimic: Joints that carry a ``<mimic>`` tag (URDF and xacro).
        packages: Where its ROS packages are: the caller's settings with every package found
            (by ``$(find)`` or a ``package://`` mesh URI) added.
        notes: One line per thing worth telling the user (a package found under another
            folder name).
    """

    path: Path
    format: str
    full: Any = field(repr=False)
    xml: str | None = field(repr=False)
    mimic: tuple[str, ...]
    packages: PackageSearch = field(default_factory=PackageSearch)
    notes: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        """The file name without its extensions (``arm.urdf.xacro`` gives ``arm``)."""
        name = self.path.name
        for suffix in (".xacro", ".urdf", ".xml"):
            name = name.removesuffix(suffix)
        return name or self.path.stem


def description_format(path: str | os.PathLike[str], format: str = "auto") -> str:
    """The format of a description file: as given, or ``"xacro"`` for a ``.xacro`` suffix and
    ``"urdf"`` otherwise.

    Raises:
        ModelError: for a format that is not one of :data:`FORMATS`.
    """
    if format not in FORMATS:
        raise ModelError(f"unknown description format {format!r}; valid: {', '.join(FORMATS)}")
    if format != "auto":
        return format
    return "xacro" if os.fspath(path).endswith(".xacro") else "urdf"


def read_description(
    path: str | os.PathLike[str],
    *,
    format: str = "auto",
    xacro_args: Mapping[str, str] | None = None,
    packages: PackageSearch | None = None,
) -> RobotDescription:
    """Read a URDF, xacro or MJCF file into a whole robot's Pinocchio model.

    Args:
        path: The file.
        format: One of :data:`FORMATS`.
        xacro_args: ``name -> value`` arguments of a xacro file (its ``<xacro:arg>``).
        packages: Where ROS packages are (:mod:`ftarm.description.packages`); its ``near``
            is the file's folder whatever it says.

    Raises:
        ModelError: for a missing or unreadable file, a file that does not parse, or xacro
            arguments given for a file that is not xacro.
        PackageNotFoundError: for a ``$(find NAME)`` that no folder holds.
    """
    file = Path(path)
    kind = description_format(file, format)
    if xacro_args and kind != "xacro":
        raise ModelError(f"xacro arguments were given, but {file.name} is not a xacro file")
    if kind == "mjcf":
        return RobotDescription(file.resolve(), "mjcf", _mjcf_model(file), None, ())
    search = dataclasses.replace(packages or PackageSearch(), near=file.absolute().parent)
    resolver = PackageResolver(search)
    environment: list[str] = []
    if kind == "xacro":
        text = parse_urdf(_expand_xacro(file, xacro_args or {}, resolver, environment), file)
    else:
        text = read_urdf(file)
    full = build_model(text.xml, file)
    _find_mesh_packages(text.xml, resolver)
    found = tuple(sorted({**dict(search.packages), **resolver.found}.items()))
    return RobotDescription(
        file.resolve(),
        kind,
        full,
        text.xml,
        text.mimic,
        dataclasses.replace(search, packages=found),
        (*resolver.notes, *_environment_notes(file, environment)),
    )


#: How a description's note on the environment begins (``ftarm lock`` copies these notes).
ENVIRONMENT_NOTE = "values of environment variables"


def _environment_notes(file: Path, names: Sequence[str]) -> tuple[str, ...]:
    """The note naming the environment variables whose values a xacro copied in, if any."""
    if not names:
        return ()
    return (
        f"{file.name}: its $(env)/$(optenv) copied the {ENVIRONMENT_NOTE} "
        f"{', '.join(names)} into the description (and so into every file made from it)",
    )


def _find_mesh_packages(xml: str, resolver: PackageResolver) -> None:
    """Look up the packages of ``package://`` meshes now, for the notes; a package not
    found is an error only when the meshes are loaded (:mod:`ftarm.description.meshes`)."""
    for match in _PACKAGE_URI.finditer(xml):
        with contextlib.suppress(PackageNotFoundError):
            resolver.find(match.group(1), match.group(2))


def build_model(xml: str, file: Path | str) -> Any:
    """``pin.buildModelFromXML``, its own output caught and told in one line.

    urdfdom prints an ``Error:`` line for an element it cannot read (an inertial mass that is
    not a number, a box with two sizes) and may still return a model without it; ftarm
    refuses such a file too, naming the problem.

    Raises:
        ModelError: naming the first problem the URDF parser reported.
    """
    failure: Exception | None = None
    with captured_output() as captured:
        try:
            full = pin.buildModelFromXML(xml)
        except Exception as exc:  # Pinocchio raises RuntimeError/ValueError with its own text
            failure = exc
    if failure is not None:
        problem = native_problem(captured.text, " ".join(str(failure).split()))
        raise ModelError(f"Pinocchio cannot build a model from {file}: {problem}")
    if "Error:" in captured.text:  # urdfdom skipped a broken element and went on
        raise ModelError(
            f"Pinocchio's URDF parser reports a problem in {file}: "
            f"{native_problem(captured.text)}; fix the file"
        )
    return full


def _check_file(file: Path, what: str) -> bytes:
    data = read_input(file, what, max_bytes=MAX_URDF_BYTES, error=ModelError)
    if _DOCTYPE.search(data):
        raise ModelError(
            f"{file} declares a DOCTYPE or XML entities, which robot descriptions do not use; "
            "ftarm refuses to read it (entities can pull other files in); remove the declaration"
        )
    return data


def _expand_xacro(
    file: Path,
    args: Mapping[str, str],
    packages: PackageResolver,
    environment: list[str] | None = None,
) -> bytes:
    """The URDF text of a xacro file, expanded with ``args`` (the ``xacro`` package), its
    ``$(find)`` from ``packages`` and its files inside that resolver's roots."""
    _check_file(file, "xacro")
    try:
        import xacro
    except ImportError:  # pragma: no cover - xacro is a dependency
        raise ModelError("reading xacro files needs the xacro package: pip install xacro") from None
    chatter = io.StringIO()
    refusals: list[FtarmError] = []
    try:
        with (
            restricted_xacro(packages) as refusals,
            recording_environment() as names,
            contextlib.redirect_stderr(chatter),
            contextlib.redirect_stdout(chatter),
        ):
            doc = xacro.process_file(str(file), mappings=dict(args))
        if environment is not None:
            environment.extend(names)
    except Exception as exc:  # xacro raises XacroException, XML and OS errors
        if refusals:  # a package or a file ftarm refused, which xacro wrapped in its own
            raise refusals[0] from None
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise ModelError(f"xacro cannot expand {file.name}: {detail}") from None
    return str(doc.toxml()).encode("utf-8")


def _mjcf_model(file: Path) -> Any:
    """The MJCF file's model (Pinocchio's parser), its root body fixed to the world."""
    data = _check_file(file, "MJCF")
    if b"<mujoco" not in data:
        raise ModelError(f"{file} is not an MJCF file: it has no <mujoco> element")
    check_mjcf_assets(file, data)
    failure: Exception | None = None
    with captured_output() as captured:
        try:
            model = pin.buildModelFromMJCF(str(file))
        except Exception as exc:  # Pinocchio raises RuntimeError/ValueError with its own text
            failure = exc
    if failure is not None:
        detail = " ".join(str(failure).split()) or type(failure).__name__
        raise ModelError(
            f"Pinocchio cannot build a model from the MJCF file {file}: "
            f"{native_problem(captured.text, detail)}"
        )
    return model
