"""Writing a synthesised arm: URDF (yourdfpy), SRDF and a registry TOML, atomically.

The URDF holds the chain of :mod:`ftarm.synthesis.dh`: joint i's origin is the modified DH
transform of
its row, its axis is local z, and ``q = 0`` is the nominal pose. Each link is drawn, for both
visual and collision geometry, as the cylinders of :mod:`ftarm.synthesis.shape` (along its straight
pieces, and a joint housing on its axis); the tool link ends in a ``tip`` frame with a small
sphere. Inertials are those of the cylinders (2 kg per metre)
so that simulators accept the file. The SRDF disables collisions between adjacent links,
which always touch at their joint. The TOML is a registry entry (``robots/README.md``) with
the pose ``nominal`` (and ``ready``, the same pose), so the arm loads back with
``ftarm audit DIR/arm.toml --pose nominal`` or ``ftarm audit --urdf DIR/arm.urdf --tip tip``.
"""

from __future__ import annotations

import itertools
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.exceptions import OutputError
from ftarm.io.files import atomic_write
from ftarm.synthesis.builder import SynthesizedArm
from ftarm.synthesis.shape import link_radius, pieces

#: File names written in the output folder.
URDF_NAME = "arm.urdf"
SRDF_NAME = "arm.srdf"
TOML_NAME = "arm.toml"

#: Link mass per metre [kg/m].
MASS_PER_METRE = 2.0

_BLUE = (0.2, 0.4, 0.8, 1.0)
_GREY = (0.6, 0.6, 0.6, 1.0)
_ORANGE = (0.9, 0.5, 0.1, 1.0)


def check_output(folder: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Check, before any work, that the arm can be written to ``folder``.

    Raises:
        OutputError: if ``folder`` exists (and ``force`` is false), is a file, or its parent
            is missing or not writable.
    """
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{path} is a file; give a folder for the arm")
    if path.exists() and not force:
        raise OutputError(f"the output folder {path} exists; pass --force to replace the arm in it")
    parent = path.resolve().parent
    if not parent.is_dir():
        raise OutputError(f"the folder {parent} does not exist; create it first")
    if not os.access(path if path.exists() else parent, os.W_OK):
        raise OutputError(f"{path if path.exists() else parent} is not writable; choose another")
    return path


def _segment(p0: NDArray[np.float64], p1: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """Origin (4 x 4, z along the segment, at its middle) and length of a cylinder p0 -> p1."""
    v = p1 - p0
    length = float(np.linalg.norm(v))
    T = np.eye(4)
    T[:3, 3] = 0.5 * (p0 + p1)
    if length > 0:
        z = v / length
        x = np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z)
        x /= np.linalg.norm(x)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    return T, length


def _cylinder_inertia(T: NDArray[np.float64], radius: float, length: float, mass: float) -> Any:
    """Inertia tensor about the link origin of a solid cylinder at ``T``."""
    local = np.diag(
        [
            mass * (3 * radius**2 + length**2) / 12,
            mass * (3 * radius**2 + length**2) / 12,
            mass * radius**2 / 2,
        ]
    )
    R, c = T[:3, :3], T[:3, 3]
    return R @ local @ R.T + mass * (float(c @ c) * np.eye(3) - np.outer(c, c))


def _link(name: str, cylinders: list[tuple[NDArray[np.float64], float, float, str]]) -> Any:
    """A yourdfpy link from cylinders ``(origin, radius, length, material)``."""
    from yourdfpy import urdf as U

    visuals, collisions = [], []
    mass_total = 0.0
    first = np.zeros(3)
    second = np.zeros((3, 3))
    for k, (T, radius, length, material) in enumerate(cylinders):
        geometry = U.Geometry(cylinder=U.Cylinder(radius=radius, length=length))
        visuals.append(
            U.Visual(
                name=f"{name}_{k}", origin=T, geometry=geometry, material=U.Material(name=material)
            )
        )
        collisions.append(U.Collision(name=f"{name}_{k}", origin=T, geometry=geometry))
        mass = max(MASS_PER_METRE * length, 1e-3)
        mass_total += mass
        first += mass * T[:3, 3]
        second += _cylinder_inertia(T, radius, length, mass)
    if mass_total == 0:
        mass_total = 1e-3
        second = np.eye(3) * 1e-9
    com = first / mass_total
    inertia = second - mass_total * (float(com @ com) * np.eye(3) - np.outer(com, com))
    origin = np.eye(4)
    origin[:3, 3] = com
    return U.Link(
        name=name,
        inertial=U.Inertial(origin=origin, mass=mass_total, inertia=inertia),
        visuals=visuals,
        collisions=collisions,
    )


def urdf_text(arm: SynthesizedArm, *, lower: float = -math.pi, upper: float = math.pi) -> str:
    """The URDF of ``arm`` as text (written with yourdfpy).

    Args:
        arm: The synthesised arm.
        lower: Lower joint limit of every joint [rad].
        upper: Upper joint limit [rad].
    """
    from yourdfpy import URDF
    from yourdfpy import urdf as U

    chain = arm.chain
    n = chain.n
    colour = {"base": "grey", "housing": "grey", "link": "blue"}
    by_link: dict[int, list[tuple[NDArray[np.float64], float, float, str]]] = {}
    for piece in pieces(chain, arm.scale):
        T, length = _segment(piece.start, piece.end)
        by_link.setdefault(piece.link, []).append((T, piece.radius, length, colour[piece.kind]))
    names = ["base_link", *[f"link{i + 1}" for i in range(n)]]
    links = [_link(name, by_link.get(i, [])) for i, name in enumerate(names)]
    joints = [
        U.Joint(
            name=f"joint{i + 1}",
            type="revolute",
            parent=names[i],
            child=names[i + 1],
            origin=chain.placements[i].copy(),
            axis=np.array([0.0, 0.0, 1.0]),
            limit=U.Limit(effort=10.0, velocity=2.0, lower=lower, upper=upper),
        )
        for i in range(n)
    ]
    r_link = link_radius(chain, arm.scale)
    tip = _link("tip", [])
    tip.visuals.append(
        U.Visual(
            name="tip_0",
            origin=np.eye(4),
            geometry=U.Geometry(sphere=U.Sphere(radius=1.5 * r_link)),
            material=U.Material(name="orange"),
        )
    )
    links.append(tip)
    joints.append(
        U.Joint(
            name="tip_joint", type="fixed", parent=f"link{n}", child="tip", origin=chain.tool.copy()
        )
    )
    materials = [
        U.Material(name=name, color=U.Color(rgba=np.array(rgba)))
        for name, rgba in (("blue", _BLUE), ("grey", _GREY), ("orange", _ORANGE))
    ]
    robot = U.Robot(name="arm", links=links, joints=joints, materials=materials)
    urdf = URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    # yourdfpy's own write_xml_string drops its keyword arguments; pretty-print its tree here.
    from lxml import etree

    text = etree.tostring(urdf.write_xml(), pretty_print=True, encoding="unicode")
    rules = _rules_note(arm).replace("--", "- -")  # "--" may not appear in a comment
    header = (
        f"<!-- Synthesised by ftarm: {arm.n}-joint arm for the {arm.task} task, "
        f"efficiency {arm.efficiency:.6f} at q = 0 (the nominal pose); {rules}. "
        "Modified DH (Craig). Licence: BSD-3-Clause. -->\n"
    )
    return '<?xml version="1.0" encoding="utf-8"?>\n' + header + text


def _rules_note(arm: SynthesizedArm) -> str:
    """What the file headers say about the link rules: met, or each rule the arm breaks (an
    ideal efficiency does not make a buildable arm)."""
    if not arm.violations:
        return "every link rule met"
    rules = ["; ".join(arm.violations)]
    return f"{len(arm.violations)} link rule(s) NOT met: " + " ".join(rules[0].split())


def srdf_text(arm: SynthesizedArm) -> str:
    """An SRDF that disables collisions between adjacent links (they touch at the joints)."""
    names = ["base_link", *[f"link{i + 1}" for i in range(arm.n)], "tip"]
    pairs = "\n".join(
        f'  <disable_collisions link1="{a}" link2="{b}" reason="Adjacent"/>'
        for a, b in itertools.pairwise(names)
    )
    return f'<?xml version="1.0"?>\n<robot name="arm">\n{pairs}\n</robot>\n'


def _toml_float(value: float) -> str:
    text = repr(float(value))
    return text if any(c in text for c in ".en") else text + ".0"


def toml_text(arm: SynthesizedArm, command: str) -> str:
    """The registry TOML of ``arm`` (``robots/README.md``), with a ``[synthesis]`` table."""
    zeros = ", ".join("0.0" for _ in range(arm.n))
    joint_list = ", ".join(f'"{j}"' for j in arm.joint_names)
    lines = [
        f"# Synthesised by ftarm: {command}",
        f"# Efficiency {arm.efficiency:.6f} at the nominal pose (q = 0); attainable: "
        f"{str(arm.attainable).lower()}; {_rules_note(arm)}.",
        'name = "arm"',
        f'description = "ftarm synthesis: {arm.n}-joint arm for the {arm.task} task, optimally '
        f'fault tolerant at its nominal pose"',
        'origin = "ftarm synthesize (written for ftarm; BSD-3-Clause)"',
        'source = "ftarm"',
        f'urdf = "{URDF_NAME}"',
        f'srdf = "{SRDF_NAME}"',
        'tip = "tip"',
        f"joints = [{joint_list}]",
        f'task = "{arm.task}"',
        f"length = {_toml_float(arm.length)}",
        "",
        "[fixed]",
        "",
        "[poses]",
        f"nominal = [{zeros}]",
        f"ready = [{zeros}]",
        "",
        "[cell]",
        "# none: a synthesised arm is a design without a mount (its first joint's housing",
        "# reaches below its base frame, so the default floor through the base would cut it);",
        "# give its cell with --cell FILE",
        "",
        "[synthesis]",
        f'command = "{command}"',
        f"failures = {arm.failures}",
        f"seed = {arm.seed}",
        f"reach = {_toml_float(arm.reach)}",
        f"min_link = {_toml_float(arm.min_link)}",
        f"efficiency = {_toml_float(arm.efficiency)}",
        f"attainable = {str(arm.attainable).lower()}",
        f"neighbourhood_radius = {_toml_float(arm.neighbourhood_radius)}",
        f"workspace_median = {_toml_float(arm.workspace_median)}",
        'convention = "modified DH (Craig): T = Rx(alpha) Tx(a) Rz(theta + q) Tz(d)"',
        f"tool_offset = {_toml_float(arm.chain.tool_offset)}",
    ]
    for row in arm.chain.dh:
        lines += [
            "",
            "[[synthesis.dh]]",
            f"a = {_toml_float(row.a)}",
            f"alpha = {_toml_float(row.alpha)}",
            f"d = {_toml_float(row.d)}",
            f"theta = {_toml_float(row.theta)}",
        ]
    return "\n".join(lines) + "\n"


def reloaded_efficiency(arm: SynthesizedArm, failures: int, *, command: str = "") -> float:
    """Efficiency at the nominal pose of the files :func:`write_arm` writes for ``arm``, loaded
    back through their TOML, from a private temporary folder.

    The files of a run are published only when it ends, so reading them back from the output
    folder would measure the files there before (an older arm, or a broken one); these are
    the same texts, written where nothing else is.

    Args:
        arm: The synthesised arm.
        failures: Joints locked at once.
        command: The command line recorded in the TOML.

    Returns:
        The efficiency (unitless, 1 = ideal).
    """
    import tempfile

    from ftarm.arm.arm import load_arm
    from ftarm.measures.locked import fault_tolerance

    texts = {
        URDF_NAME: urdf_text(arm),
        SRDF_NAME: srdf_text(arm),
        TOML_NAME: toml_text(arm, command),
    }
    with tempfile.TemporaryDirectory(prefix="ftarm-reload-") as folder:
        for name, text in texts.items():
            Path(folder, name).write_text(text, encoding="utf-8")
        loaded = load_arm(str(Path(folder, TOML_NAME)))
        return float(fault_tolerance(loaded.jacobian(loaded.pose("nominal")), failures).efficiency)


def write_arm(
    arm: SynthesizedArm, folder: str | os.PathLike[str], *, command: str, force: bool = False
) -> dict[str, Path]:
    """Write ``arm.urdf``, ``arm.srdf`` and ``arm.toml`` into ``folder`` (created if needed).

    Args:
        arm: The synthesised arm.
        folder: The output folder.
        command: The command line that made it (recorded in the TOML).
        force: Replace the files of an existing folder.

    Returns:
        The paths written, by kind (``urdf``, ``srdf``, ``toml``).

    Raises:
        OutputError: as :func:`check_output`, or when a file cannot be written.
    """
    path = check_output(folder, force=force)
    texts = {"urdf": urdf_text(arm), "srdf": srdf_text(arm), "toml": toml_text(arm, command)}
    try:
        path.mkdir(parents=False, exist_ok=force)
    except OSError as exc:
        raise OutputError(f"cannot create the output folder {path}: {exc.strerror}") from None
    names = {"urdf": URDF_NAME, "srdf": SRDF_NAME, "toml": TOML_NAME}
    return {kind: atomic_write(path / names[kind], texts[kind]) for kind in names}
