"""The reliability table: every bad input, signal, race and numerical edge ftarm is tried on.

The table is :data:`SECTIONS`, one section per class of problem, each with its cases (see
:mod:`reliability_kit` for the kinds of case and the rules every refused run must follow).
``tests/test_reliability.py`` runs every case; ``scripts/docs/reliability_page.py`` renders
docs/reliability.md from this table, with the messages of real runs, and a test fails when the
page is stale. A new case goes into the section of its class; a new class is a new section.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np
from cli_helpers import terminal_dispositions
from reliability_kit import (
    FAILURE_COMMANDS,
    POSE_COMMANDS,
    ROBOT_COMMANDS,
    SECRET,
    Bad,
    Case,
    Check,
    Fixtures,
    Lib,
    Line,
    Outcome,
    Proc,
    Section,
    Setup,
    assert_keywords,
    call_main,
    fixture_writer,
    message_line,
)

import ftarm
from ftarm.cell.obstacles import load_cell
from ftarm.description.urdf import MAX_TREE_DEPTH

P3 = "planar_3r"

#: Commands that take ROBOT but are not run by the robot-input matrix (see the cell-map-reach
#: section for their own inputs).
NOT_IN_MATRIX = ("map", "reach", "plan", "limits")

LOCK = ("lock", P3, "--joint", "joint1", "--at", "0", "--out")


# --------------------------------------------------------------------------------------------
# Fixture files: small planar 3-joint URDFs, good and bad, and trajectory CSVs
# --------------------------------------------------------------------------------------------


def _link(name: str, extra: str = "") -> str:
    return f'  <link name="{name}">{extra}</link>\n' if extra else f'  <link name="{name}"/>\n'


def _joint(
    name: str,
    parent: str,
    child: str,
    kind: str = "revolute",
    extra: str = "",
    *,
    xyz: str | None = None,
    axis: str = "0 0 1",
    limit: str = '<limit lower="-2" upper="2" effort="1" velocity="1"/>',
) -> str:
    if xyz is None:
        xyz = "0 0 0" if parent in ("base", "world") else "0.3 0 0"
    limit = limit if kind in ("revolute", "prismatic") else ""
    axis_tag = f'<axis xyz="{axis}"/>' if kind not in ("fixed", "floating") else ""
    return (
        f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/>{axis_tag}{limit}{extra}</joint>\n'
    )


def _robot(body: str, name: str = "arm", head: str = '<?xml version="1.0"?>\n') -> str:
    return f'{head}<robot name="{name}">\n{body}</robot>\n'


def _planar3(base: str = "base", **j3: str) -> str:
    return (
        "".join(_link(n) for n in (base, "l1", "l2", "tip"))
        + _joint("j1", base, "l1")
        + _joint("j2", "l1", "l2")
        + _joint("j3", "l2", "tip", **j3)
    )


def _put(d: Path, fx: dict[str, Path], name: str, content: str | bytes) -> None:
    path = d / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    fx[name.split(".")[0]] = path


@fixture_writer
def _first_round(d: Path) -> dict[str, Path]:
    fx: dict[str, Path] = {}

    def put(name: str, content: str | bytes) -> None:
        _put(d, fx, name, content)

    put("good.urdf", _robot(_planar3(), "good"))
    fx["missing"] = d / "missing.urdf"
    fx["folder"] = d / "folder.urdf"
    fx["folder"].mkdir(exist_ok=True)
    put("unreadable.urdf", _robot(_planar3(), "unreadable"))
    put("notutf8.urdf", _robot(_planar3(), "caf\xe9").encode("latin-1"))
    put("malformed.urdf", _robot(_planar3()).replace("</robot>", "<link name='x'>\n"))
    put("notrobot.urdf", '<?xml version="1.0"?>\n<sdf version="1.6"><model name="m"/></sdf>\n')
    put("nojoints.urdf", _robot(_link("base")))
    put(
        "fixedonly.urdf",
        _robot(
            "".join(_link(n) for n in ("base", "l1", "l2"))
            + _joint("f1", "base", "l1", "fixed")
            + _joint("f2", "l1", "l2", "floating")
        ),
    )
    put(
        "branched.urdf",
        _robot(
            "".join(_link(n) for n in ("base", "a1", "a2", "b1", "b2"))
            + _joint("ja1", "base", "a1")
            + _joint("ja2", "a1", "a2")
            + _joint("jb1", "base", "b1")
            + _joint("jb2", "b1", "b2")
        ),
    )
    secret = d / "secret.txt"
    secret.write_text(SECRET + "\n", encoding="utf-8")
    fx["secret"] = secret
    doctype = f'<!DOCTYPE robot [<!ENTITY x SYSTEM "file://{secret}">]>\n'
    xxe_body = _planar3().replace('<link name="base"/>', '<link name="base">&x;</link>')
    put("xxe.urdf", _robot(xxe_body, "&x;", head='<?xml version="1.0"?>\n' + doctype))
    # The same in UTF-16: the bytes of "<!DOCTYPE" are not ASCII any more.
    head16 = '<?xml version="1.0" encoding="UTF-16"?>\n' + doctype
    put("xxe16.urdf", _robot(xxe_body, "arm", head=head16).encode("utf-16"))
    put(
        "mimic.urdf",
        _robot(
            _planar3()
            + _link("finger")
            + _joint("jm", "tip", "finger", extra='<mimic joint="j3" multiplier="1"/>')
        ),
    )
    put(
        "floating.urdf",
        _robot(_link("world") + _planar3() + _joint("float", "world", "base", "floating")),
    )
    put("afile.txt", "a regular file, not a folder\n")
    csv = {
        "t_good": "time,joint1,joint2,joint3\n0,0,0,0\n1,0.1,0.2,0.3\n",
        "t_missing": "time,joint1,joint2\n0,0,0\n",
        "t_unknown": "time,joint1,joint2,joint3,elbow\n0,0,0,0,0\n",
        "t_nonnumeric": "joint1,joint2,joint3\n0,abc,0\n",
        "t_empty": "",
        "t_header": "joint1,joint2,joint3\n",
        "t_nan": "joint1,joint2,joint3\n0,nan,0\n",
        "t_outside": "joint1,joint2,joint3\n0,9,0\n",
        "t_short": "joint1,joint2,joint3\n0,0\n",
        "t_twice": "joint1,joint2,joint3,joint1\n0,0,0,0\n",
    }
    for name, text in csv.items():
        put(f"{name}.csv", text)
    put("t_notutf8.csv", b"joint1,joint2,joint3\n\xff\xfe,0,0\n")
    fx["t_folder"] = d / "t_folder.csv"
    fx["t_folder"].mkdir(exist_ok=True)
    return fx


#: A small valid ASCII STL (one triangle); the secret's copy carries the secret in its name.
STL = (
    "solid {name}\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 0.1 0 0\n"
    "   vertex 0 0.1 0\n  endloop\n endfacet\nendsolid {name}\n"
)

#: A Collada file whose texture image is ``{image}``.
DAE = """<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <library_images><image id="t"><init_from>{image}</init_from></image></library_images>
</COLLADA>
"""


def _visual(filename: str) -> str:
    return f'<visual><geometry><mesh filename="{filename}"/></geometry></visual>'


def _with_mesh(filename: str) -> str:
    """The planar arm with one mesh on its first moving link."""
    return _robot(_planar3().replace('<link name="l1"/>', _link("l1", _visual(filename))))


@fixture_writer
def _mesh_files(d: Path) -> dict[str, Path]:
    """URDFs in their own folders whose meshes point inside and outside them."""
    fx: dict[str, Path] = {}
    secret_mesh = d / "secret_mesh.stl"
    secret_mesh.write_text(STL.format(name=SECRET))
    (d / "secret.png").write_bytes(b"\x89PNG" + SECRET.encode())
    cases = {
        "m_inside": "link.stl",
        "m_absolute": str(secret_mesh),
        "m_file_uri": f"file://{secret_mesh}",
        "m_dotdot": "../secret_mesh.stl",
        "m_package_escape": "package://../secret_mesh.stl",
        "m_symlink": "link_out.stl",
        "m_http": "http://example.com/link.stl",
        "m_missing": "nowhere.stl",
        "m_not_mesh": "notes.stl",
        "m_folder": "meshes",
        "m_texture_out": "textured.dae",
        "m_no_package": "package://nopkg/link.stl",
    }
    for name, filename in cases.items():
        folder = d / name
        folder.mkdir()
        (folder / "link.stl").write_text(STL.format(name="inside"))
        (folder / "notes.stl").write_text("these are my notes, not a mesh\n")
        (folder / "meshes").mkdir()
        (folder / "link_out.stl").symlink_to(secret_mesh)
        (folder / "textured.dae").write_text(DAE.format(image="../secret.png"))
        _put(folder, fx, f"{name}.urdf", _with_mesh(filename))
    (d / "secret.xacro").write_text(f"<robot><!-- {SECRET} --></robot>\n")
    (d / "secret.yaml").write_text(f"length: 0.3  # {SECRET}\n")
    include = '<xacro:include filename="../secret.xacro"/>'
    yaml = "${xacro.load_yaml('../secret.yaml').length}"
    for name, text in {
        "x_include_out": _xacro_arm("0.3").replace("<link ", include + "<link ", 1),
        "x_yaml_out": _xacro_arm(yaml),
    }.items():
        (d / name).mkdir()
        _put(d / name, fx, f"{name}.urdf.xacro", text)
    cells = d / "cells"
    cells.mkdir()
    (cells / "jig.stl").write_text(STL.format(name="inside"))
    (cells / "link_out.stl").symlink_to(secret_mesh)
    for name, filename in {
        "c_mesh_inside": "jig.stl",
        "c_mesh_dotdot": "../secret_mesh.stl",
        "c_mesh_absolute": str(secret_mesh),
        "c_mesh_symlink": "link_out.stl",
    }.items():
        cell = f'[[obstacle]]\ntype = "mesh"\nfile = "{filename}"\nposition = [2, 2, 0]\n'
        _put(cells, fx, f"{name}.toml", cell)
    return fx


def _deep_chain(n: int) -> str:
    links = "".join(_link(f"c{i}") for i in range(n + 1))
    joints = "".join(_joint(f"k{i}", f"c{i}", f"c{i + 1}", xyz="0.01 0 0") for i in range(n))
    return _robot(links + joints)


@fixture_writer
def _bad_structure(d: Path) -> dict[str, Path]:
    """URDFs that Pinocchio's parser reports in lines of its own, or not at all."""
    fx: dict[str, Path] = {}
    limit = '<limit lower="-2" upper="2" effort="1" velocity="1"/>'
    urdfs = {
        "s_no_limit": _robot(_planar3(limit="")),
        "s_two_joints": _robot(_planar3() + _link("extra") + _joint("j3", "tip", "extra")),
        "s_two_links": _robot(_planar3() + _link("l2")),
        "s_nan_origin": _robot(_planar3(xyz="nan 0 0")),
        "s_inf_limit": _robot(_planar3(limit=limit.replace('lower="-2"', 'lower="-inf"'))),
        "s_two_parents": _robot(_planar3() + _joint("j4", "base", "l2")),
        "s_cycle": _robot(_planar3() + _joint("j4", "tip", "base")),
        "s_two_roots": _robot(_planar3() + _link("loose")),
        "s_nested": _robot(
            _planar3().replace('<link name="l1"/>', _link("l1", "<a>" * 500 + "</a>" * 500))
        ),
        "s_deep_chain": _deep_chain(MAX_TREE_DEPTH + 5),
        "s_bad_type": _robot(_planar3(kind="hinge")),
        "s_axis_two": _robot(_planar3(axis="0 1")),
        "s_missing_child": _robot(_planar3() + _joint("j4", "tip", "nowhere")),
        "s_mimic_unknown": _robot(_planar3(extra='<mimic joint="nobody"/>')),
        "s_no_effort": _robot(_planar3(limit=limit.replace(' effort="1"', ""))),
        "s_bad_mass": _robot(
            _planar3().replace(
                '<link name="l1"/>', _link("l1", '<inertial><mass value="abc"/></inertial>')
            )
        ),
        "s_zero_axis": _robot(_planar3(axis="0 0 0")),
        "s_inverted": _robot(_planar3(limit=limit.replace('"-2"', '"3"'))),
        "s_equal": _robot(_planar3(limit=limit.replace('"-2"', '"2"'))),
        "s_huge_origin": _robot(_planar3(xyz="1e200 0 0")),
    }
    for name, text in urdfs.items():
        _put(d, fx, f"{name}.urdf", text)
    return fx


def make_unreadable(fx: Fixtures, stack: contextlib.ExitStack) -> None:
    """Make fx['unreadable'] unreadable: chmod 000, and as root (who reads anyway) fake EACCES."""
    path = fx["unreadable"]
    path.chmod(0)
    if os.geteuid() == 0:
        real_open = os.open
        target = os.path.abspath(path)

        def fake_open(file, flags, *args, **kwargs):  # type: ignore[no-untyped-def]
            if os.path.abspath(os.fspath(file)) == target:
                raise PermissionError(errno.EACCES, "Permission denied", os.fspath(file))
            return real_open(file, flags, *args, **kwargs)

        real_read_bytes = Path.read_bytes

        def fake_read_bytes(self: Path) -> bytes:
            if os.path.abspath(self) == target:
                raise PermissionError(errno.EACCES, "Permission denied", str(self))
            return real_read_bytes(self)

        stack.enter_context(mock.patch("os.open", fake_open))
        stack.enter_context(mock.patch.object(Path, "read_bytes", fake_read_bytes))


# --------------------------------------------------------------------------------------------
# Helpers of the process and check cases
# --------------------------------------------------------------------------------------------


def ftarm_process(
    *argv: str, cwd: Path, timeout: float = 300, **kwargs: object
) -> subprocess.CompletedProcess[str]:
    """Run ``python -m ftarm ARGV`` to the end (the timeout only guards against a hang)."""
    return subprocess.run(  # type: ignore[call-overload,no-any-return]
        [sys.executable, "-m", "ftarm", *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
        **kwargs,
    )


def refused_process(
    argv: tuple[str, ...], status: int, keywords: tuple[str, ...]
) -> Callable[[Fixtures, Path], Outcome]:
    """A process case: the run is refused with one line and writes nothing."""
    from reliability_kit import all_text, expand, normalise

    def run(fx: Fixtures, work: Path) -> Outcome:
        out = work / "out"
        args = expand(argv, fx, out)
        proc = ftarm_process(*args, cwd=work)
        line = message_line(args, proc.returncode, proc.stdout, proc.stderr, status)
        assert_keywords(line, keywords)
        assert not list(out.iterdir()), "a refused run wrote a file"
        assert SECRET not in all_text(work) and SECRET not in proc.stderr
        return Outcome(proc.returncode, normalise(line, fx, work))

    return run


# --------------------------------------------------------------------------------------------
# Robot inputs, for every command that takes ROBOT
# --------------------------------------------------------------------------------------------

ROBOT_INPUTS: list[Case] = [
    # -- the URDF file ---------------------------------------------------------------------
    Bad(
        "urdf-missing", "--urdf: file does not exist", ("--urdf", "{missing}"), ("does not exist",)
    ),
    Bad("urdf-folder", "--urdf: a folder", ("--urdf", "{folder}"), ("directory|folder",)),
    Bad(
        "urdf-unreadable",
        "--urdf: unreadable file (chmod 000; as root, EACCES is simulated)",
        ("--urdf", "{unreadable}"),
        ("cannot read", "permission denied"),
        setup=make_unreadable,
    ),
    Bad(
        "urdf-not-utf8",
        "--urdf: bytes that are not UTF-8",
        ("--urdf", "{notutf8}"),
        ("well-formed|utf-8",),
    ),
    Bad("urdf-malformed", "--urdf: malformed XML", ("--urdf", "{malformed}"), ("well-formed",)),
    Bad(
        "urdf-not-robot",
        "--urdf: root element is not <robot> (an SDF)",
        ("--urdf", "{notrobot}"),
        ("not a urdf", "<robot>"),
    ),
    Bad("urdf-no-joints", "--urdf: no joints", ("--urdf", "{nojoints}"), ("no joints",)),
    Bad(
        "urdf-no-movable-joints",
        "--urdf: only fixed and floating joints",
        ("--urdf", "{fixedonly}"),
        ("no movable joints",),
    ),
    Bad(
        "urdf-branched-no-tip",
        "--urdf: branched robot, no --tip",
        ("--urdf", "{branched}"),
        ("branched", "--tip", "a2", "b2"),
    ),
    Bad(
        "urdf-xxe",
        "--urdf: DOCTYPE with an external entity (file:// of a secret file)",
        ("--urdf", "{xxe}"),
        ("doctype",),
    ),
    Bad(
        "urdf-xxe-utf16",
        "--urdf: the same external entity, file in UTF-16",
        ("--urdf", "{xxe16}"),
        ("entity|doctype",),
    ),
    Bad(
        "mimic-joint-requested",
        "--joints names a <mimic> joint",
        ("--urdf", "{mimic}", "--joints", "j1,j2,jm"),
        ("mimic", "'jm'"),
    ),
    Bad(
        "floating-joint-requested",
        "--joints names a floating joint",
        ("--urdf", "{floating}", "--joints", "float,j1,j2"),
        ("floating", "fixed base"),
    ),
    # -- tip and joints -------------------------------------------------------------------
    Bad(
        "tip-unknown-urdf",
        "--tip: a frame that does not exist (URDF)",
        ("--urdf", "{good}", "--tip", "tipp"),
        ("'tipp' does not exist", "did you mean 'tip'"),
    ),
    Bad(
        "tip-unknown-registry",
        "--tip: a frame that does not exist (registry arm)",
        (P3, "--tip", "tipp"),
        ("'tipp' does not exist", "did you mean 'tip'"),
    ),
    Bad(
        "tip-at-root",
        "--tip: the root link (no joint before it)",
        ("--urdf", "{good}", "--tip", "base"),
        ("no movable joints",),
    ),
    Bad(
        "joints-unknown",
        "--joints: a name not in the model",
        ("--urdf", "{good}", "--joints", "j1,j9"),
        ("'j9'", "not a movable joint", "did you mean"),
    ),
    Bad(
        "joints-unknown-registry",
        "--joints: a name not in the model (registry arm)",
        (P3, "--joints", "joint1,jointx"),
        ("'jointx'", "not a movable joint", "did you mean"),
    ),
    Bad(
        "joints-off-chain",
        "--joints: a joint not on the chain to --tip",
        ("--urdf", "{branched}", "--tip", "a2", "--joints", "ja1,jb1"),
        ("'jb1'", "not on the chain", "ja1, ja2"),
    ),
    Bad(
        "joints-twice",
        "--joints: a joint named twice",
        ("--urdf", "{good}", "--joints", "j1,j1"),
        ("twice",),
    ),
    Bad("joints-empty", "--joints ''", (P3, "--joints", ""), ("no movable joints",)),
    Bad(
        "joints-single",
        "--joints: a single arm joint (nothing is left after a failure)",
        (P3, "--joints", "joint1"),
        ("joint|n - 1",),
        commands=tuple(c for c in ROBOT_COMMANDS if c != "lock"),
    ),
    # -- the robot ----------------------------------------------------------------------------
    Bad(
        "robot-unknown",
        "ROBOT: an unknown name",
        ("planar3r",),
        ("unknown robot 'planar3r'", "did you mean 'planar_3r'"),
    ),
    Bad("robot-missing", "neither ROBOT nor --urdf", (), ("give a robot name", "--urdf")),
    Bad(
        "robot-and-urdf",
        "both ROBOT and --urdf",
        (P3, "--urdf", "{good}"),
        ("give a robot name", "not both"),
    ),
    # -- task and length ----------------------------------------------------------------------
    Bad(
        "task-unknown",
        "--task: an unknown name",
        (P3, "--task", "planer"),
        ("unknown task 'planer'", "did you mean 'planar'"),
    ),
    Bad("task-row-twice", "--task x,x", (P3, "--task", "x,x"), ("at most once",)),
    Bad("task-row-unknown", "--task x,q", (P3, "--task", "x,q"), ("unknown row 'q'", "wz")),
    Bad("length-zero", "--length 0", (P3, "--length", "0"), ("length", "positive")),
    Bad("length-negative", "--length -1", (P3, "--length", "-1"), ("length", "positive")),
    Bad("length-nan", "--length nan", (P3, "--length", "nan"), ("length", "positive")),
    Bad("length-inf", "--length inf", (P3, "--length", "inf"), ("length", "positive")),
    Bad("length-not-a-number", "--length abc", (P3, "--length", "abc"), ("--length", "float")),
    # -- the pose -----------------------------------------------------------------------------
    Bad(
        "q-wrong-length",
        "--q with 2 values for 3 joints",
        (P3, "--q", "0,0"),
        ("3 values", "joint1, joint2, joint3"),
        commands=POSE_COMMANDS,
    ),
    Bad("q-nan", "--q nan,0,0", (P3, "--q", "nan,0,0"), ("nan",), commands=POSE_COMMANDS),
    Bad("q-inf", "--q inf,0,0", (P3, "--q", "inf,0,0"), ("inf",), commands=POSE_COMMANDS),
    Bad(
        "q-not-numbers",
        "--q a,b,c",
        (P3, "--q", "a,b,c"),
        ("--q", "numbers"),
        commands=POSE_COMMANDS,
    ),
    Bad(
        "q-outside-limits",
        "--q outside the joint limits",
        (P3, "--q", "0,0,9"),
        ("joint3", "outside its limits", "--allow-outside-limits"),
        commands=POSE_COMMANDS,
    ),
    Bad(
        "pose-unknown",
        "--pose: an unknown name",
        (P3, "--pose", "bogus"),
        ("no pose 'bogus'", "ready"),
        commands=POSE_COMMANDS,
    ),
    Bad(
        "pose-and-q",
        "both --pose and --q",
        (P3, "--pose", "zero", "--q", "0,0,0"),
        ("--pose", "--q", "not both"),
        commands=POSE_COMMANDS,
    ),
    # -- failures -------------------------------------------------------------------------------
    Bad(
        "failures-zero",
        "--failures 0",
        (P3, "--failures", "0"),
        ("failures", "between 1 and n - 1"),
        commands=FAILURE_COMMANDS,
    ),
    Bad(
        "failures-n",
        "--failures n (3 of 3 joints)",
        (P3, "--failures", "3"),
        ("failures", "between 1 and n - 1"),
        commands=FAILURE_COMMANDS,
    ),
    Bad(
        "failures-negative",
        "--failures -1",
        (P3, "--failures", "-1"),
        ("failures", "between 1 and n - 1"),
        commands=FAILURE_COMMANDS,
    ),
    Bad(
        "max-subsets-exceeded",
        "C(n, k) over --max-subsets",
        (P3, "--failures", "2", "--max-subsets", "1"),
        ("subsets", "--max-subsets"),
        commands=FAILURE_COMMANDS,
    ),
]


# --------------------------------------------------------------------------------------------
# Inputs of one command
# --------------------------------------------------------------------------------------------

COMMAND_INPUTS: list[Case] = [
    # -- lock ---------------------------------------------------------------------------------
    Line(
        "lock-unknown-joint",
        "--joint: not an arm joint",
        ("lock", P3, "--joint", "joint9", "--at", "0", "--out", "{out}/locked.urdf"),
        ("'joint9'", "not a joint", "did you mean"),
    ),
    Line(
        "lock-at-outside-limits",
        "--at outside the joint's limits",
        ("lock", P3, "--joint", "joint1", "--at", "9", "--out", "{out}/locked.urdf"),
        ("outside its limits", "--allow-outside-limits"),
    ),
    Line(
        "lock-at-nan",
        "--at nan",
        ("lock", P3, "--joint", "joint1", "--at", "nan", "--out", "{out}/locked.urdf"),
        ("--at", "finite"),
    ),
    Line(
        "lock-at-inf",
        "--at inf",
        ("lock", P3, "--joint", "joint1", "--at", "inf", "--out", "{out}/locked.urdf"),
        ("--at", "finite"),
    ),
    Line(
        "lock-out-under-a-file",
        "--out FILE/sub/x.urdf (its folder cannot exist)",
        (*LOCK, "{afile}/sub/locked.urdf"),
        ("folder", "does not exist"),
    ),
    Line(
        "lock-out-missing-folder",
        "--out in a folder that does not exist",
        (*LOCK, "{out}/nowhere/locked.urdf"),
        ("folder", "does not exist"),
    ),
    Line("lock-out-is-a-folder", "--out a folder", (*LOCK, "{out}"), ("directory|folder",)),
    Line(
        "lock-out-exists",
        "--out an existing file, no --force",
        (*LOCK, "{out}/locked.urdf"),
        ("exists", "--force"),
        existing=("locked.urdf",),
    ),
    # -- optimize -------------------------------------------------------------------------------
    Line(
        "optimize-effort-zero",
        "--effort 0",
        ("optimize", P3, "--effort", "0"),
        ("--effort", "positive"),
    ),
    Line(
        "optimize-effort-negative",
        "--effort -1",
        ("optimize", P3, "--effort", "-1"),
        ("--effort", "positive"),
    ),
    Line(
        "optimize-effort-nan",
        "--effort nan",
        ("optimize", P3, "--effort", "nan"),
        ("--effort", "positive"),
    ),
    Line(
        "optimize-target-unreachable",
        "--target out of reach",
        ("optimize", P3, "--effort", "0.05", "--target", "5,5,5"),
        ("no pose", "target", "within reach"),
    ),
    Line(
        "optimize-target-wrong-count",
        "--target with 2 values",
        ("optimize", P3, "--effort", "0.05", "--target", "1,2"),
        ("--target", "x,y,z"),
    ),
    Line(
        "optimize-target-nan",
        "--target nan,0,0",
        ("optimize", P3, "--effort", "0.05", "--target", "nan,0,0"),
        ("--target", "finite"),
    ),
    Line(
        "optimize-target-not-numbers",
        "--target a,b,c",
        ("optimize", P3, "--effort", "0.05", "--target", "a,b,c"),
        ("--target", "numbers"),
    ),
    Line(
        "optimize-objective-unknown",
        "--objective bogus",
        ("optimize", P3, "--effort", "0.05", "--objective", "bogus"),
        ("--objective", "worst-case"),
    ),
    Line(
        "optimize-objective-k2",
        "--objective relative-manipulability --failures 2",
        (
            "optimize",
            P3,
            "--effort",
            "0.05",
            "--failures",
            "2",
            "--objective",
            "relative-manipulability",
        ),
        ("relative-manipulability", "single failures"),
    ),
    Line(
        "optimize-objective-slowed-share",
        "--objective slowed:2 (a speed share outside [0, 1])",
        ("optimize", P3, "--effort", "0.05", "--objective", "slowed:2"),
        ("slowed", "[0, 1]"),
    ),
    Line(
        "map-objective-slowed-share",
        "map --objective slowed:-1 (a speed share outside [0, 1])",
        ("map", P3, "--objective", "slowed:-1", "--out", "{out}"),
        ("slowed", "[0, 1]"),
    ),
    Line(
        "optimize-objective-no-value",
        "--objective worst-case:1 (a value for an objective that takes none)",
        ("optimize", P3, "--effort", "0.05", "--objective", "worst-case:1"),
        ("worst-case", "takes no value"),
    ),
    Line(
        "optimize-out-under-a-file",
        "--out FILE/sub",
        ("optimize", P3, "--effort", "0.05", "--out", "{afile}/sub"),
        ("cannot create the output folder",),
    ),
    Line(
        "optimize-out-exists",
        "--out folder holding the result, no --force",
        ("optimize", P3, "--effort", "0.05", "--out", "{out}"),
        ("exists", "--force"),
        existing=("planar_3r_best_pose.json",),
    ),
    # -- compare --------------------------------------------------------------------------------
    Line(
        "compare-out-under-a-file",
        "--out FILE/sub",
        ("compare", P3, "--out", "{afile}/sub"),
        ("cannot create the output folder",),
    ),
    Line(
        "compare-out-exists",
        "--out folder holding the figure, no --force",
        ("compare", P3, "--out", "{out}"),
        ("exists", "--force"),
        existing=("planar_3r_compare.png",),
    ),
    Line(
        "compare-best-effort-zero",
        "--pose best --effort 0",
        ("compare", P3, "--pose", "best", "--effort", "0"),
        ("--effort", "positive"),
    ),
    Line(
        "compare-best-and-q",
        "--pose best with --q",
        ("compare", P3, "--pose", "best", "--q", "0,0,0"),
        ("not both",),
    ),
    # -- audit: workspace and outputs -------------------------------------------------------
    Line(
        "audit-out-without-samples",
        "--out at a single pose",
        ("audit", P3, "--out", "{out}"),
        ("--out goes with",),
    ),
    Line(
        "audit-samples-and-trajectory",
        "--samples with --trajectory",
        ("audit", P3, "--samples", "4", "--trajectory", "{t_good}"),
        ("not both",),
    ),
    Line(
        "audit-samples-zero",
        "--samples 0",
        ("audit", P3, "--samples", "0"),
        ("--samples", "at least 1"),
    ),
    Line(
        "audit-samples-threshold-nan",
        "--samples 4 --threshold nan",
        ("audit", P3, "--samples", "4", "--threshold", "nan"),
        ("--threshold", "finite"),
    ),
    Line(
        "audit-samples-failures-n",
        "--samples 4 --failures 3 --out DIR",
        ("audit", P3, "--samples", "4", "--failures", "3", "--out", "{out}"),
        ("failures", "between 1 and n - 1"),
    ),
    Line(
        "audit-samples-out-under-a-file",
        "--samples 4 --out FILE/sub",
        ("audit", P3, "--samples", "4", "--out", "{afile}/sub"),
        ("cannot create the output folder",),
    ),
    Line(
        "audit-samples-out-exists",
        "--samples --out: the CSV exists, no --force",
        ("audit", P3, "--samples", "4", "--out", "{out}"),
        ("exists", "--force"),
        existing=("planar_3r_workspace.csv",),
    ),
    Line(
        "audit-samples-png-exists",
        "--samples --out: only the PNG exists (the CSV must not be written either)",
        ("audit", P3, "--samples", "4", "--out", "{out}"),
        ("exists", "--force"),
        existing=("planar_3r_workspace.png",),
    ),
    # -- audit: trajectory CSV --------------------------------------------------------------
    Line(
        "trajectory-missing-file",
        "--trajectory: no such file",
        ("audit", P3, "--trajectory", "{out}/none.csv", "--out", "{out}"),
        ("trajectory file", "does not exist"),
    ),
    Line(
        "trajectory-folder",
        "--trajectory: a folder",
        ("audit", P3, "--trajectory", "{t_folder}", "--out", "{out}"),
        ("directory|folder",),
    ),
    Line(
        "trajectory-missing-column",
        "CSV without a column for joint3",
        ("audit", P3, "--trajectory", "{t_missing}", "--out", "{out}"),
        ("no column for joint 'joint3'",),
    ),
    Line(
        "trajectory-unknown-column",
        "CSV with a column 'elbow'",
        ("audit", P3, "--trajectory", "{t_unknown}", "--out", "{out}"),
        ("unknown column 'elbow'", "joint1, joint2, joint3"),
    ),
    Line(
        "trajectory-non-numeric",
        "CSV with a cell 'abc'",
        ("audit", P3, "--trajectory", "{t_nonnumeric}", "--out", "{out}"),
        ("line 2", "'joint2'", "not a number"),
    ),
    Line(
        "trajectory-empty",
        "empty CSV",
        ("audit", P3, "--trajectory", "{t_empty}", "--out", "{out}"),
        ("empty", "header"),
    ),
    Line(
        "trajectory-header-only",
        "CSV with a header and no rows",
        ("audit", P3, "--trajectory", "{t_header}", "--out", "{out}"),
        ("no rows",),
    ),
    Line(
        "trajectory-nan",
        "CSV with a cell 'nan'",
        ("audit", P3, "--trajectory", "{t_nan}", "--out", "{out}"),
        ("nan",),
    ),
    Line(
        "trajectory-outside-limits",
        "CSV row outside the joint limits",
        ("audit", P3, "--trajectory", "{t_outside}", "--out", "{out}"),
        ("outside its limits", "--allow-outside-limits"),
    ),
    Line(
        "trajectory-short-row",
        "CSV row with fewer cells than the header",
        ("audit", P3, "--trajectory", "{t_short}", "--out", "{out}"),
        ("line 2", "2 cells"),
    ),
    Line(
        "trajectory-column-twice",
        "CSV naming a column twice",
        ("audit", P3, "--trajectory", "{t_twice}", "--out", "{out}"),
        ("twice",),
    ),
    Line(
        "trajectory-not-utf8",
        "CSV bytes that are not UTF-8",
        ("audit", P3, "--trajectory", "{t_notutf8}", "--out", "{out}"),
        ("utf-8",),
    ),
    Line(
        "trajectory-out-exists",
        "--trajectory --out: the figure exists, no --force",
        ("audit", P3, "--trajectory", "{t_good}", "--out", "{out}"),
        ("exists", "--force"),
        existing=("planar_3r_trajectory.png",),
    ),
    # -- design ---------------------------------------------------------------------------------
    Line("design-m-equals-n", "design 3 3 (m >= n)", ("design", "3", "3"), ("1 <= m < n",)),
    Line("design-m-zero", "design 0 4 (m < 1)", ("design", "0", "4"), ("1 <= m < n",)),
    Line("design-m-above-n", "design 4 3 (m > n)", ("design", "4", "3"), ("1 <= m < n",)),
    Line(
        "design-not-integer",
        "design a 3",
        ("design", "a", "3"),
        ("'m'", "not a valid integer"),
    ),
    Line(
        "design-failures-zero",
        "design 2 3 --failures 0",
        ("design", "2", "3", "--failures", "0"),
        ("failures", "between 1 and n - 1"),
    ),
    Line(
        "design-failures-n",
        "design 2 3 --failures 3",
        ("design", "2", "3", "--failures", "3"),
        ("failures", "between 1 and n - 1"),
    ),
    Line("design-tol-zero", "design --tol 0", ("design", "2", "3", "--tol", "0"), ("tol",)),
    Line(
        "design-two-failures-tol-nan",
        "design 2 4 --failures 2 --tol nan (the two-failure search does not use it: still refused)",
        ("design", "2", "4", "--failures", "2", "--tol", "nan"),
        ("tol must be a positive number",),
    ),
    Line(
        "design-two-failures-max-sweeps-zero",
        "design 2 4 --failures 2 --max-sweeps 0",
        ("design", "2", "4", "--failures", "2", "--max-sweeps", "0"),
        ("max_sweeps must be at least 1",),
    ),
    Line(
        "design-max-sweeps-zero",
        "design --max-sweeps 0",
        ("design", "2", "3", "--max-sweeps", "0"),
        ("max_sweeps",),
    ),
    Line(
        "design-no-convergence",
        "design 2 3 --max-sweeps 1 --tol 1e-300 (not an input error: status 1)",
        ("design", "2", "3", "--max-sweeps", "1", "--tol", "1e-300"),
        ("did not converge", "raise max_sweeps"),
        status=1,
    ),
    # -- atlas, paper, robots, the group ------------------------------------------------------
    Line(
        "atlas-unknown-robot",
        "atlas --robots bogus",
        ("atlas", "--robots", "bogus", "--out", "{out}"),
        ("unknown robot 'bogus'", "planar_3r"),
    ),
    Line(
        "atlas-robots-empty",
        "atlas --robots '' (an empty atlas is no atlas)",
        ("atlas", "--robots", "", "--out", "{out}"),
        ("--robots", "names no arm"),
    ),
    Line(
        "atlas-check-robots-empty",
        "atlas --check --robots ','",
        ("atlas", "--check", "--robots", ",", "--out", "{out}"),
        ("--robots", "names no arm"),
    ),
    Line(
        "atlas-close-robot-name",
        "atlas --robots planar3r",
        ("atlas", "--robots", "planar3r", "--out", "{out}"),
        ("did you mean 'planar_3r'",),
    ),
    Line(
        "atlas-out-under-a-file",
        "atlas --out FILE/sub",
        ("atlas", "--robots", P3, "--out", "{afile}/sub"),
        ("cannot create the output folder",),
    ),
    Line(
        "atlas-out-exists",
        "atlas --out: atlas.md exists, no --force",
        ("atlas", "--robots", P3, "--out", "{out}"),
        ("atlas.md exists", "--force"),
        existing=("atlas.md",),
    ),
    Line(
        "atlas-json-exists",
        "atlas --out: only atlas.json exists (atlas.md must not be written either)",
        ("atlas", "--robots", P3, "--out", "{out}"),
        ("atlas.json exists", "--force"),
        existing=("atlas.json",),
    ),
    Line("paper-max-n", "paper --max-n 1", ("paper", "--max-n", "1"), ("--max-n", "2<=x")),
    Line("robots-bad-option", "robots --bogus", ("robots", "--bogus"), ("no such option",)),
    Line("unknown-command", "ftarm bogus", ("bogus",), ("no such command 'bogus'",)),
]

SHOW = ("show", P3, "--lock", "1", "--html")
LINES_SHOW = [
    Line(
        "show-lock-unknown",
        "--lock: not an arm joint",
        ("show", P3, "--lock", "joint9", "--html", "{out}/show.html"),
        ("'joint9'", "not a joint", "did you mean"),
    ),
    Line(
        "show-lock-number",
        "--lock 9 (3 joints)",
        ("show", P3, "--lock", "9", "--html", "{out}/show.html"),
        ("joints 1 to 3",),
    ),
    Line(
        "show-visual-mesh-missing",
        "a visual mesh that does not exist (audit and the other commands run without it)",
        ("show", "--urdf", "{v_no_visual}", "--lock", "1", "--html", "{out}/show.html"),
        ("does not exist", "--package or --package-dir", "only drawing"),
    ),
    Line(
        "show-map-other-tool",
        "--map: a map made with --tool, replayed without it",
        ("show", P3, "--map", "{tool_map}", "--html", "{out}/show.html"),
        ("made for another arm", "tool 0.1,0,0 (here none)", "--tool 0.1,0,0"),
    ),
    Line(
        "show-lock-missing",
        "no --lock and no --all",
        ("show", P3, "--html", "{out}/show.html"),
        ("--lock",),
    ),
    Line(
        "show-html-under-a-file",
        "--html FILE/sub/x.html",
        (*SHOW, "{afile}/sub/show.html"),
        ("folder", "does not exist"),
    ),
    Line("show-html-folder", "--html a folder", (*SHOW, "{out}"), ("directory|folder",)),
    Line(
        "show-html-exists",
        "--html an existing file, no --force",
        (*SHOW, "{out}/show.html"),
        ("exists", "--force"),
        existing=("show.html",),
    ),
    Line(
        "show-force-without-html",
        "--force without --html",
        ("show", P3, "--lock", "1", "--force"),
        ("--force goes with --html",),
    ),
    Line(
        "show-radius-zero",
        "--motion circle --radius 0",
        (
            "show",
            P3,
            "--lock",
            "1",
            "--motion",
            "circle",
            "--radius",
            "0",
            "--html",
            "{out}/show.html",
        ),
        ("--radius",),
    ),
]


def _audit_json(*argv: str) -> dict:
    import json

    status, out, err = call_main(["audit", *argv, "--json"])
    assert status == 0, err
    return json.loads(out)


def check_mimic_locked(fx: Fixtures, work: Path) -> None:
    assert _audit_json("--urdf", str(fx["mimic"]))["joint_names"] == ["j1", "j2", "j3"]


def check_floating_locked(fx: Fixtures, work: Path) -> None:
    payload = _audit_json("--urdf", str(fx["floating"]))
    assert payload["joint_names"] == ["j1", "j2", "j3"]
    assert payload["tip"] == "tip"


def check_outside_limits_flag(fx: Fixtures, work: Path) -> None:
    payload = _audit_json(P3, "--q", "0,0,9", "--allow-outside-limits")
    assert payload["q"] == [0.0, 0.0, 9.0]


def check_force_replaces(fx: Fixtures, work: Path) -> None:
    dest = work / "locked.urdf"
    dest.write_text("OLD\n")
    status, out, err = call_main([*LOCK, str(dest), "--force"])
    assert status == 0, err
    assert "<robot" in dest.read_text()


def check_debug_raises(fx: Fixtures, work: Path) -> None:
    from ftarm.cli import main

    for argv in (
        ["--debug", "audit", "--urdf", str(fx["missing"])],
        ["audit", "--urdf", str(fx["missing"]), "--debug"],
    ):
        try:
            main(argv)
        except ftarm.ModelError as exc:
            assert "does not exist" in str(exc)
        else:
            raise AssertionError("--debug did not raise")


def check_process_debug(fx: Fixtures, work: Path) -> None:
    proc = ftarm_process("--debug", "audit", "--urdf", str(fx["missing"]), cwd=work)
    assert proc.returncode != 0
    assert "Traceback" in proc.stderr and "ModelError" in proc.stderr


def check_internal_error_one_line(fx: Fixtures, work: Path) -> None:
    import ftarm.arm.registry

    def broken() -> None:
        raise RuntimeError("first line\nsecond line")

    with mock.patch.object(ftarm.arm.registry, "registry", broken):
        status, out, err = call_main(["robots"])
    line = message_line(["robots"], status, out, err, 1, internal=True)
    assert "internal error" in line and "--debug" in line


def check_hierarchy(fx: Fixtures, work: Path) -> None:
    import ftarm.exceptions

    classes = [
        v
        for v in vars(ftarm.exceptions).values()
        if isinstance(v, type) and issubclass(v, BaseException)
    ]
    assert len(classes) >= 8
    for cls in classes:
        assert issubclass(cls, ftarm.FtarmError), cls
        assert cls.exit_status in (1, 2)
    assert ftarm.ConvergenceError.exit_status == 1
    assert ftarm.InvalidInputError.exit_status == 2


#: The commands that write files, with the arguments of a small run.
WRITING = {
    "lock": ["lock", P3, "--joint", "joint2", "--at", "0.5", "--out", "{out}/locked.urdf"],
    "optimize": ["optimize", P3, "--effort", "0.05", "--out", "{out}"],
    "audit-samples": ["audit", P3, "--samples", "8", "--out", "{out}"],
    "audit-trajectory": ["audit", P3, "--trajectory", "{t_good}", "--out", "{out}"],
    "compare": ["compare", P3, "--out", "{out}"],
    "atlas": ["atlas", "--robots", P3, "--out", "{out}"],
    "show": ["show", P3, "--lock", "2", "--html", "{out}/show.html"],
}


def published(fx: Fixtures, work: Path, argv: list[str]) -> tuple[list[Path], list[tuple]]:
    """Run a writing command; return the files it wrote and how each appeared (rename/link)."""
    from reliability_kit import chdir, expand

    appeared: list[tuple[str, Path, Path]] = []
    real_replace, real_link = os.replace, os.link

    def replace(src, dst, *args, **kwargs):  # type: ignore[no-untyped-def]
        appeared.append(("rename", Path(src).resolve(), Path(dst).resolve()))
        return real_replace(src, dst, *args, **kwargs)

    def link(src, dst, *args, **kwargs):  # type: ignore[no-untyped-def]
        appeared.append(("link", Path(src).resolve(), Path(dst).resolve()))
        return real_link(src, dst, *args, **kwargs)

    args = expand(argv, fx, work / "out")
    with mock.patch("os.replace", replace), mock.patch("os.link", link), chdir(work):
        status, out, err = call_main(args)
    assert status == 0, err
    written = [p.resolve() for p in work.rglob("*") if p.is_file()]
    return written, appeared


def check_atomic(name: str) -> Callable[[Fixtures, Path], None]:
    def check(fx: Fixtures, work: Path) -> None:
        written, appeared = published(fx, work, WRITING[name])
        assert written, "the command wrote nothing"
        for path in written:
            assert any(dst == path and src.parent == path.parent for _, src, dst in appeared), (
                f"{path.name} did not appear by a rename or link from its folder"
            )
        assert not [p for p in written if p.name.endswith(".part")]

    return check


def check_interrupted_write(fx: Fixtures, work: Path) -> None:
    import ftarm.io.files

    dest = work / "locked.urdf"
    dest.write_text("OLD\n")

    def interrupted(fd: int) -> None:
        raise KeyboardInterrupt

    argv = [*LOCK, str(dest), "--force"]
    with mock.patch.object(ftarm.io.files.os, "fsync", interrupted):
        status, out, err = call_main(argv)
    line = message_line(argv, status, out, err, 130, internal=True)
    assert "interrupted" in line
    assert dest.read_text() == "OLD\n"
    assert sorted(p.name for p in work.iterdir()) == ["locked.urdf", "out"]


def _arm() -> ftarm.Arm:
    return ftarm.load_arm(P3)


LIBRARY: list[Case] = [
    Lib(
        "givens-start-not-orthogonal",
        "ftarm.givens_design(3, 4, start=np.ones((4, 4)))",
        lambda fx: ftarm.givens_design(3, 4, start=np.ones((4, 4))),
        ftarm.NotOrthogonalError,
        ("not orthogonal",),
    ),
    Lib(
        "givens-start-wrong-shape",
        "ftarm.givens_design(3, 4, start=np.eye(3))",
        lambda fx: ftarm.givens_design(3, 4, start=np.eye(3)),
        ftarm.InvalidInputError,
        ("4 x 4",),
    ),
    Lib(
        "givens-start-nan",
        "ftarm.givens_design(3, 4, start=np.full((4, 4), np.nan))",
        lambda fx: ftarm.givens_design(3, 4, start=np.full((4, 4), np.nan)),
        ftarm.InvalidInputError,
        ("nan",),
    ),
    Lib(
        "givens-m-equals-n",
        "ftarm.givens_design(4, 4)",
        lambda fx: ftarm.givens_design(4, 4),
        ftarm.InvalidInputError,
        ("1 <= m < n",),
    ),
    Lib(
        "givens-no-convergence",
        "ftarm.givens_design(2, 3, max_sweeps=1, tol=1e-300)",
        lambda fx: ftarm.givens_design(2, 3, max_sweeps=1, tol=1e-300),
        ftarm.ConvergenceError,
        ("did not converge",),
    ),
    Lib(
        "fault-tolerance-nan",
        "ftarm.fault_tolerance([[1, nan, 0], [0, 1, 1]])",
        lambda fx: ftarm.fault_tolerance(np.array([[1.0, np.nan, 0.0], [0.0, 1.0, 1.0]])),
        ftarm.InvalidInputError,
        ("nan",),
    ),
    Lib(
        "fault-tolerance-not-numeric",
        "ftarm.fault_tolerance('abc')",
        lambda fx: ftarm.fault_tolerance("abc"),
        ftarm.InvalidInputError,
        ("numeric",),
    ),
    Lib(
        "fault-tolerance-failures-zero",
        "ftarm.fault_tolerance(np.ones((2, 3)), 0)",
        lambda fx: ftarm.fault_tolerance(np.ones((2, 3)), 0),
        ftarm.InvalidInputError,
        ("between 1 and n - 1",),
    ),
    Lib(
        "fault-tolerance-no-directions",
        "ftarm.fault_tolerance(np.eye(2, 3), directions=False).directions",
        lambda fx: ftarm.fault_tolerance(np.eye(2, 3), directions=False).directions,
        ftarm.InvalidInputError,
        ("directions=False", "fault_tolerance(J)"),
    ),
    Lib(
        "too-many-subsets",
        "ftarm.fault_tolerance(np.ones((2, 30)), 15)",
        lambda fx: ftarm.fault_tolerance(np.ones((2, 30)), 15),
        ftarm.TooManySubsetsError,
        ("max_subsets",),
    ),
    Lib(
        "load-arm-unknown",
        "ftarm.load_arm('planar3r')",
        lambda fx: ftarm.load_arm("planar3r"),
        ftarm.RobotNotFoundError,
        ("did you mean 'planar_3r'",),
    ),
    Lib(
        "load-arm-bad-task",
        "ftarm.load_arm('planar_3r', task='planer')",
        lambda fx: ftarm.load_arm(P3, task="planer"),
        ftarm.InvalidInputError,
        ("did you mean 'planar'",),
    ),
    Lib(
        "check-q-wrong-length",
        "ftarm.load_arm('planar_3r').check_q([0, 0])",
        lambda fx: _arm().check_q([0.0, 0.0]),
        ftarm.InvalidInputError,
        ("3 values",),
    ),
    Lib(
        "check-q-outside-limits",
        "ftarm.load_arm('planar_3r').check_q([0, 0, 9])",
        lambda fx: _arm().check_q([0.0, 0.0, 9.0]),
        ftarm.InvalidInputError,
        ("outside its limits", "move it inside"),
    ),
    Lib(
        "resolve-task-length-zero",
        "ftarm.resolve_task('pose', 0)",
        lambda fx: ftarm.resolve_task("pose", 0),
        ftarm.InvalidInputError,
        ("positive",),
    ),
]

FIRST_ROUND_CHECKS: list[Case] = [
    Check(
        "mimic-joints-locked",
        "A URDF with a `<mimic>` joint at the end of the chain",
        "loads with the joints before it (`j1, j2, j3`): the mimic joint is locked",
        check_mimic_locked,
    ),
    Check(
        "floating-base-locked",
        "A URDF whose arm hangs below a `floating` joint",
        "loads with `j1, j2, j3`, tip `tip`: the base is fixed",
        check_floating_locked,
    ),
    Check(
        "outside-limits-with-flag",
        "`ftarm audit planar_3r --q 0,0,9 --allow-outside-limits`",
        "accepted (status 0)",
        check_outside_limits_flag,
    ),
    Check(
        "force-replaces",
        "`ftarm lock … --out EXISTING --force`",
        "replaces the file",
        check_force_replaces,
    ),
    Check(
        "debug-raises",
        "`--debug`, before or after the command",
        "raises the `ModelError` instead of printing one line",
        check_debug_raises,
    ),
    Check(
        "process-debug-traceback",
        "`python -m ftarm --debug audit --urdf missing.urdf`",
        "prints a traceback",
        check_process_debug,
    ),
    Check(
        "internal-error-one-line",
        "An unexpected exception whose text has a newline",
        "one line, status 1, `internal error`, `--debug`",
        check_internal_error_one_line,
    ),
    Check(
        "exception-hierarchy",
        "Every exception class in `ftarm/exceptions.py`",
        "derives from `FtarmError` and has exit status 2 (1 for `ConvergenceError`)",
        check_hierarchy,
    ),
    *[
        Check(
            f"atomic-{name}",
            f"Every file `ftarm {' '.join(argv[:1])}` writes (`{name}`)",
            "appears by a rename or a link of a temporary file in the same folder; no `.part` "
            "file is left",
            check_atomic(name),
        )
        for name, argv in WRITING.items()
    ],
    Check(
        "interrupted-write-keeps-old-file",
        "An interrupt during `lock --force` (simulated in `fsync`)",
        "`ftarm: error: interrupted`; the old file is unchanged and no temporary file is left",
        check_interrupted_write,
    ),
    Proc(
        "process-urdf-missing",
        "A real process: a missing URDF",
        "python -m ftarm audit --urdf <tmp>/missing.urdf",
        refused_process(("audit", "--urdf", "{missing}"), 2, ("does not exist",)),
    ),
    Proc(
        "process-urdf-xxe",
        "A real process: a URDF with an external entity (the secret is not leaked)",
        "python -m ftarm lock --urdf <tmp>/xxe.urdf --joint j1 --at 0 --out <out>/locked.urdf",
        refused_process(
            ("lock", "--urdf", "{xxe}", "--joint", "j1", "--at", "0", "--out", "{out}/locked.urdf"),
            2,
            ("doctype",),
        ),
    ),
    Proc(
        "process-q-nan",
        "A real process: NaN in --q",
        "python -m ftarm compare planar_3r --q nan,0,0",
        refused_process(("compare", P3, "--q", "nan,0,0"), 2, ("nan",)),
    ),
    Proc(
        "process-design-m-equals-n",
        "A real process: design 3 3",
        "python -m ftarm design 3 3",
        refused_process(("design", "3", "3"), 2, ("1 <= m < n",)),
    ),
]


# --------------------------------------------------------------------------------------------
# 0. A robot description that would run code
# --------------------------------------------------------------------------------------------

#: Where a payload that got through would leave its mark (the test checks it never appears).
CODE_MARKER = "ftarm-code-ran"


def _xacro_arm(expression: str) -> str:
    """The planar 3R as xacro, its first link's length given by ``expression``."""
    text = _robot(_planar3(), "x3").replace(
        "<robot ", '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" ', 1
    )
    return text.replace('xyz="0.3 0 0"', f'xyz="{expression} 0 0"', 1)


def _macro_bomb(levels: int) -> str:
    """A xacro whose macro m<i> calls m<i-1> twice: 2^levels links from a few hundred bytes."""
    macros = '<xacro:macro name="m0"><link name="bomb"/></xacro:macro>\n' + "".join(
        f'<xacro:macro name="m{i}"><xacro:m{i - 1}/><xacro:m{i - 1}/></xacro:macro>\n'
        for i in range(1, levels + 1)
    )
    return _xacro_arm("0.3").replace("<link ", f"{macros}<xacro:m{levels}/><link ", 1)


def _string_bomb(levels: int, lazy: bool = True) -> str:
    """A xacro whose property p<i> is p<i-1> twice over: a string of 2^levels characters."""
    attribute = "" if lazy else ' lazy_eval="false"'
    props = '<xacro:property name="p0" value="ab"/>\n' + "".join(
        f'<xacro:property name="p{i}" value="${{p{i - 1}}}${{p{i - 1}}}"{attribute}/>\n'
        for i in range(1, levels + 1)
    )
    return _xacro_arm(f"${{p{levels}}}").replace("<link ", f"{props}<link ", 1)


@fixture_writer
def _visual_files(d: Path) -> dict[str, Path]:
    """A planar arm whose visual mesh is missing (a collision-only package)."""
    visual = '<visual><geometry><mesh filename="meshes/visual/l1.stl"/></geometry></visual>'
    body = _planar3().replace('  <link name="l1"/>\n', _link("l1", visual), 1)
    fx: dict[str, Path] = {}
    _put(d, fx, "v_no_visual.urdf", _robot(body, "novisual"))
    return fx


@fixture_writer
def _map_files(d: Path) -> dict[str, Path]:
    """A map of planar_3r made with a 0.1 m tool, with its identity beside it."""
    from ftarm.arm.arm import load_arm
    from ftarm.workmap.identity import identity_path, map_identity

    arm = load_arm(P3, tool=(0.1, 0, 0))
    q = arm.pose("ready")
    tip = arm.tip_pose(q)[1]
    rows = ["x,y,z,reachable,worst_case,index,critical_joint,joint1,joint2,joint3,value,converged"]
    for dx in (0.0, 0.1):
        centre = ",".join(f"{v:.6f}" for v in tip + np.array([dx, 0.0, 0.0]))
        pose = ",".join(repr(float(v)) for v in q)
        rows.append(f"{centre},1,0.2,0.2,joint2,{pose},0.2,1")
    text = "\n".join(rows) + "\n"
    fx: dict[str, Path] = {}
    _put(d, fx, "tool_map.csv", text)
    identity = map_identity(arm, None, 0.1, text)
    identity_path(fx["tool_map"]).write_text(json.dumps(identity), encoding="utf-8")
    return fx


@fixture_writer
def _bomb_files(d: Path) -> dict[str, Path]:
    fx: dict[str, Path] = {}
    _put(d, fx, "x_macro_bomb.urdf.xacro", _macro_bomb(24))
    _put(d, fx, "x_string_bomb.urdf.xacro", _string_bomb(31))
    _put(d, fx, "x_string_eager.urdf.xacro", _string_bomb(31, lazy=False))
    name = _string_bomb(31).replace('xyz="${p31} 0 0"', 'xyz="0.3 0 0"', 1)
    name = name.replace('<link name="tip"/>', '<link name="tip${p31}"/>')
    _put(d, fx, "x_string_name.urdf.xacro", name)
    return fx


@fixture_writer
def _code_files(d: Path) -> dict[str, Path]:
    fx: dict[str, Path] = {}
    marker = d / CODE_MARKER
    escape = (
        "${python.vars(python.type(python.vars(python.type(xacro.load_yaml))"
        "['_' + '_globals_' + '_']))['_' + '_get_' + '_']"
        "(python.vars(python.type(xacro.load_yaml))['_' + '_globals_' + '_'], xacro.load_yaml)"
        f"['os'].system('touch {marker}')}}"
    )
    _put(d, fx, "x_escape.urdf.xacro", _xacro_arm(escape))
    _put(d, fx, "x_type.urdf.xacro", _xacro_arm("${python.type(1)}"))
    _put(d, fx, "x_format.urdf.xacro", _xacro_arm("${'x'.format(1)}"))
    _put(d, fx, "x_lambda.urdf.xacro", _xacro_arm("${(lambda: 1)()}"))
    _put(d, fx, "x_eval.urdf.xacro", _xacro_arm("$(eval open)"))
    _put(d, fx, "x_huge.urdf.xacro", _xacro_arm("${len('x' * 10**10)}"))
    return fx


def check_no_code_ran(fx: Fixtures, work: Path) -> None:
    """No payload left its mark, and a benign xacro still loads with its arithmetic."""
    assert not (fx.folder / CODE_MARKER).exists(), "a xacro payload ran"
    path = work / "ok.urdf.xacro"
    path.write_text(_xacro_arm("${0.5 * 2}"), encoding="utf-8")
    assert ftarm.load_arm(path).n == 3


CODE: list[Case] = [
    Line(
        "xacro-macro-bomb",
        "a xacro of 24 macros, each calling the previous one twice (2^24 links)",
        ("audit", "--urdf", "{x_macro_bomb}"),
        ("element expansions", "grow without bound"),
    ),
    Line(
        "xacro-string-bomb",
        "a xacro of 31 properties, each the previous one twice (a 2^32-character string)",
        ("audit", "--urdf", "{x_string_bomb}"),
        ("a text of more than", "grow without bound"),
    ),
    Line(
        "xacro-string-bomb-eager",
        'the same with every property evaluated at once (lazy_eval="false")',
        (
            "lock",
            "--urdf",
            "{x_string_eager}",
            "--joint",
            "j1",
            "--at",
            "0",
            "--out",
            "{out}/a.urdf",
        ),
        ("a text of more than",),
    ),
    Line(
        "xacro-string-bomb-name",
        "the same string used as a link's name",
        ("inspect", "--urdf", "{x_string_name}"),
        ("a text of more than",),
    ),
    Bad(
        "xacro-escape",
        "a xacro expression that climbs from `python.type` and `python.vars` to `os.system`",
        ("--urdf", "{x_escape}"),
        ("xacro cannot expand", "does not evaluate", "python.vars"),
    ),
    Bad(
        "xacro-type",
        "`${python.type(1)}`",
        ("--urdf", "{x_type}"),
        ("does not evaluate", "python.type"),
    ),
    Bad(
        "xacro-format",
        "`${'x'.format(1)}` (format strings reach attributes)",
        ("--urdf", "{x_format}"),
        ("does not evaluate", ".format"),
    ),
    Bad(
        "xacro-lambda",
        "a lambda",
        ("--urdf", "{x_lambda}"),
        ("does not evaluate", "lambda"),
    ),
    Bad(
        "xacro-eval-builtins",
        "`$(eval open)` (xacro evaluates `$(eval ...)` with Python's builtins)",
        ("--urdf", "{x_eval}"),
        ("name 'open' is not defined",),
    ),
    Bad(
        "xacro-huge",
        "`${len('x' * 10**10)}` (10 GB of string)",
        ("--urdf", "{x_huge}"),
        ("does not evaluate", "more than 1000000"),
    ),
    Check(
        "xacro-no-code",
        "Every payload above, run by every command",
        "runs nothing (the file the escape would create never appears), and a xacro with "
        "plain arithmetic still loads",
        check_no_code_ran,
    ),
]


# --------------------------------------------------------------------------------------------
# 1. Files outside what the user named
# --------------------------------------------------------------------------------------------

SHOW_HTML = ("--lock", "1", "--html", "{out}/show.html")


def _show(urdf: str) -> tuple[str, ...]:
    return ("show", "--urdf", "{" + urdf + "}", *SHOW_HTML)


def _embedded_bytes(value: Any) -> bytes:
    """Every string and binary blob inside decoded meshcat commands, joined."""
    if isinstance(value, dict):
        return b"".join(_embedded_bytes(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return b"".join(_embedded_bytes(v) for v in value)
    if isinstance(value, str):
        return value.encode("utf-8", "replace")
    if isinstance(value, (bytes, bytearray)):
        return bytes(value)
    data = getattr(value, "data", None)  # umsgpack.Ext
    return bytes(data) if isinstance(data, (bytes, bytearray)) else b""


def check_mesh_inside(fx: Fixtures, work: Path) -> None:
    """A mesh inside the URDF's folder is drawn and embedded; the secret is not."""
    from ftarm.viewer import decode_page_commands

    page = work / "out" / "show.html"
    status, out, err = call_main(
        ["show", "--urdf", str(fx["m_inside"]), "--lock", "1", "--html", str(page)]
    )
    assert status == 0, err
    text = page.read_text()
    embedded = _embedded_bytes(decode_page_commands(text))
    assert b"solid inside" in embedded, "the inside mesh was not embedded"
    assert SECRET not in text and SECRET.encode() not in embedded


def check_registry_meshes(fx: Fixtures, work: Path) -> None:
    """Every registry arm's meshes resolve inside its folders (nothing legitimate is refused)."""
    import pinocchio as pin

    from ftarm.arm.registry import registry

    for name in registry():
        kin = ftarm.load_arm(name).kin
        for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
            kin.geometry_model(kind)


OUTSIDE: list[Case] = [
    Line(
        "mesh-absolute-path",
        "a mesh given as an absolute path outside the URDF's folder",
        _show("m_absolute"),
        ("secret_mesh.stl", "outside", "move it inside"),
    ),
    Line(
        "mesh-file-uri",
        "the same as a file:// URI",
        _show("m_file_uri"),
        ("outside",),
    ),
    Line(
        "mesh-dotdot",
        "a relative path that climbs out (../secret_mesh.stl)",
        _show("m_dotdot"),
        ("outside",),
    ),
    Line(
        "mesh-package-escape",
        "package://../secret_mesh.stl (out of the package folder)",
        _show("m_package_escape"),
        ("outside",),
    ),
    Line(
        "mesh-symlink-out",
        "a mesh in the folder that is a symbolic link to a file outside",
        _show("m_symlink"),
        ("link_out.stl", "outside"),
    ),
    Line(
        "mesh-texture-out",
        "a Collada mesh in the folder whose texture image is outside (the page embeds textures)",
        _show("m_texture_out"),
        ("texture", "secret.png", "outside"),
    ),
    Line(
        "mesh-http",
        "a mesh URI with another scheme (http://)",
        _show("m_http"),
        ("http://", "package://, file://"),
    ),
    Line(
        "mesh-no-package",
        "package://nopkg/... where no package folder holds nopkg",
        _show("m_no_package"),
        ("no package folder", "--package", "--package-dir"),
    ),
    Line(
        "xacro-include-out",
        "a xacro that includes a file outside its folder and the package folders",
        ("audit", "--urdf", "{x_include_out}"),
        ("secret.xacro", "outside", "--package"),
    ),
    Line(
        "xacro-yaml-out",
        "a xacro that loads a YAML file outside its folder and the package folders",
        ("audit", "--urdf", "{x_yaml_out}"),
        ("secret.yaml", "outside", "--package"),
    ),
    Line(
        "cell-mesh-dotdot",
        "a cell's mesh obstacle whose file climbs out of the cell file's folder (../)",
        ("show", P3, "--cell", "{c_mesh_dotdot}", *SHOW_HTML),
        ("secret_mesh.stl", "outside the cell file's folder", "move it inside"),
    ),
    Line(
        "cell-mesh-absolute",
        "a cell's mesh obstacle given as an absolute path outside the cell file's folder",
        ("show", P3, "--cell", "{c_mesh_absolute}", *SHOW_HTML),
        ("secret_mesh.stl", "outside the cell file's folder"),
    ),
    Line(
        "cell-mesh-symlink",
        "a cell's mesh obstacle in the folder that is a symbolic link to a file outside",
        ("optimize", P3, "--effort", "0.05", "--cell", "{c_mesh_symlink}", "--out", "{out}"),
        ("secret_mesh.stl", "outside the cell file's folder"),
    ),
    Lib(
        "cell-mesh-load-cell",
        "ftarm.cell.load_cell(<tmp>/cells/c_mesh_dotdot.toml)",
        lambda fx: load_cell(fx["c_mesh_dotdot"]),
        ftarm.CellError,
        ("outside the cell file's folder",),
        what="the same through the library",
    ),
    Check(
        "mesh-inside",
        "A mesh inside the URDF's folder",
        "is drawn, and the page embeds it and nothing else from the disk (the secret file "
        "beside the folder is not in the page)",
        check_mesh_inside,
    ),
    Check(
        "registry-meshes-inside",
        "Every visual and collision mesh of every registry arm",
        "resolves inside the arm's folders: the rule refuses nothing legitimate",
        check_registry_meshes,
    ),
]


# --------------------------------------------------------------------------------------------
# 2. User errors reported as internal errors
# --------------------------------------------------------------------------------------------


#: A small MJCF arm (three hinges, capsules).
MJCF = """<mujoco model="arm3">
  <compiler angle="radian"/>
  <worldbody>
    <body name="link1" pos="0 0 0.1">
      <joint name="j1" type="hinge" axis="0 0 1" range="-2.5 2.5" limited="true"/>
      <geom type="capsule" size="0.02" fromto="0 0 0 0 0 0.3"/>
      <body name="link2" pos="0 0 0.3" quat="0.7071067811865476 0.7071067811865476 0 0">
        <joint name="j2" type="hinge" axis="0 0 1" range="-2 2" limited="true"/>
        <geom type="capsule" size="0.02" fromto="0 0 0 0.25 0 0"/>
        <body name="link3" pos="0.25 0 0">
          <joint name="j3" type="hinge" axis="0 1 0" range="-1.5 1.5" limited="true"/>
          <geom type="capsule" size="0.02" fromto="0 0 0 0.2 0 0"/>
          <body name="tip" pos="0.2 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
_MJCF_GEOM2 = '<geom type="capsule" size="0.02" fromto="0 0 0 0.25 0 0"/>'


@fixture_writer
def _user_error_files(d: Path) -> dict[str, Path]:
    fx: dict[str, Path] = {}
    for name in ("sparse.urdf", "t_sparse.csv"):
        path = d / name
        with path.open("wb") as handle:
            handle.truncate(5 * 2**30)  # 5 GiB that take no disk space
        fx[name.split(".")[0]] = path
    _put(d, fx, "t_field.csv", "joint1,joint2,joint3\n0," + "1" * 200_000 + ",0\n")
    _put(d, fx, "t_nul.csv", b"joint1,joint2,joint3\n0,\0,0\n")
    (d / "a_folder" / "atlas.md").mkdir(parents=True)
    fx["a_folder"] = d / "a_folder"
    (d / "a_latin1").mkdir()
    (d / "a_latin1" / "atlas.md").write_bytes("# Atlas, r\xe9sum\xe9\n".encode("latin-1"))
    fx["a_latin1"] = d / "a_latin1"
    _put(d, fx, "c_type_list.toml", '[[obstacle]]\ntype = ["box"]\nsize = [1, 1, 1]\n')
    _put(d, fx, "c_type_number.toml", "[[obstacle]]\ntype = 3\nsize = [1, 1, 1]\n")
    _put(d, fx, "c_type_table.toml", "[[obstacle]]\ntype = { box = 1 }\nsize = [1, 1, 1]\n")
    _put(d, fx, "c_type_empty.toml", '[[obstacle]]\ntype = ""\nsize = [1, 1, 1]\n')
    bom_cell = '[[obstacle]]\ntype = "sphere"\nposition = [5, 0, 0]\nradius = -1\n'
    _put(d, fx, "c_bom.toml", b"\xef\xbb\xbf" + bom_cell.encode())
    _put(d, fx, "t_bom.csv", b"\xef\xbb\xbfx,y\n0.4,0.1\n0.5,nope\n")
    _put(d, fx, "p_bom.csv", b"\xef\xbb\xbft,x,y\n0,0.4,0.1\n1,0.4,nope\n")
    _put(d, fx, "t_underscore.csv", "x,y\n0.4,1_5\n")
    _put(d, fx, "t_indic.csv", "x,y\n0.4,\u0661\n")
    _put(d, fx, "p_underscore.csv", "t,x,y\n0,0.4,0.1\n1_0,0.4,0.1\n")
    _put(d, fx, "tr_underscore.csv", "joint1,joint2,joint3\n0,1_5,0\n")
    _put(d, fx, "mj_undefined.xml", MJCF.replace(_MJCF_GEOM2, '<geom type="mesh" mesh="nothere"/>'))
    part = '<include file="part.xml"/><body name="link3"'
    _put(d, fx, "mj_include.xml", MJCF.replace('<body name="link3"', part))
    return fx


def full_disk(fx: Fixtures, stack: contextlib.ExitStack) -> None:
    """The disk fills up while the file is written (ENOSPC from fsync)."""
    import ftarm.io.files

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    stack.enter_context(mock.patch.object(ftarm.io.files.os, "fsync", full))


def run_out_of_memory(fx: Fixtures, stack: contextlib.ExitStack) -> None:
    """An allocation no cap caught fails (simulated in the arm's batch Jacobians)."""

    def huge(self: object, Q: object) -> None:
        raise MemoryError("Unable to allocate 7.28 TiB for an array")

    stack.enter_context(mock.patch.object(ftarm.Arm, "jacobians", huge))


def map_out_of_memory(fx: Fixtures, stack: contextlib.ExitStack) -> None:
    """The map's per-cell arrays do not fit (the first of them fails as NumPy fails)."""
    import ftarm.workmap.binning

    def short(self: object, count: int, n: int) -> None:
        raise MemoryError(f"Unable to allocate for an array with shape ({count}, 3, {n})")

    stack.enter_context(mock.patch.object(ftarm.workmap.binning._Best, "__init__", short))


def audit_out_of_memory(fx: Fixtures, stack: contextlib.ExitStack) -> None:
    """A workspace audit's result arrays do not fit (``np.empty`` of the samples fails)."""
    import ftarm.audit.audit

    class Short:
        def empty(self, shape: Any, *args: Any, **kwargs: Any) -> Any:
            if shape == 40_000_000:
                raise MemoryError(f"Unable to allocate for an array with shape ({shape},)")
            return np.empty(shape, *args, **kwargs)

        def __getattr__(self, name: str) -> Any:
            return getattr(np, name)

    stack.enter_context(mock.patch.object(ftarm.audit.audit, "np", Short()))


def chunk_out_of_memory(module: str, name: str) -> Setup:
    """A sweep's chunk function (``module.name``) runs out of memory as NumPy does."""

    def setup(fx: Fixtures, stack: contextlib.ExitStack) -> None:
        import importlib

        def short(*args: Any) -> Any:
            raise MemoryError("Unable to allocate 1.50 MiB for an array with shape (65537, 3)")

        stack.enter_context(mock.patch.object(importlib.import_module(module), name, short))

    return setup


def centres_out_of_memory(fx: Fixtures, stack: contextlib.ExitStack) -> None:
    """The cell centres of a region do not fit (``np.arange`` of the cells fails)."""
    import ftarm.workmap.grid

    class Short:
        def arange(self, *args: Any, **kwargs: Any) -> Any:
            raise MemoryError("Unable to allocate 7.45 GiB for an array")

        def __getattr__(self, name: str) -> Any:
            return getattr(np, name)

    stack.enter_context(mock.patch.object(ftarm.workmap.grid, "np", Short()))


# A real file-size limit (RLIMIT_FSIZE): writing beyond it fails with EFBIG, a real OS error
# on the same path as a full disk. The child sets the limit, then becomes ftarm.
_LIMITED = (
    "import os, resource, sys\n"
    "resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))\n"
    "os.execv(sys.executable, [sys.executable, '-m', 'ftarm', *sys.argv[1:]])\n"
)


def file_size_limit(fx: Fixtures, work: Path) -> Outcome:
    from reliability_kit import normalise

    argv = ["audit", "panda", "--samples", "100000", "--out", "new"]
    proc = subprocess.run(
        [sys.executable, "-c", _LIMITED, *argv],
        capture_output=True,
        text=True,
        cwd=work,
        timeout=HANG,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert proc.returncode == 2 and proc.stdout == "", (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr and lines[-1].startswith("ftarm: error: "), lines
    assert_keywords(lines[-1], ("cannot write", "panda_workspace.csv", "File too large"))
    assert not (work / "new").exists(), "a failed run left its folder or files"
    return Outcome(2, normalise(lines[-1].removeprefix("ftarm: error: "), fx, work))


LONG = "n" * 300

USER_ERRORS: list[Case] = [
    Line(
        "cell-type-list",
        'a cell obstacle of `type = ["box"]` (a list, not a name)',
        ("optimize", "panda", "--effort", "0.02", "--cell", "{c_type_list}", "--out", "{out}"),
        ("type must be one of", "['box']"),
    ),
    Line(
        "cell-type-number",
        "a cell obstacle of `type = 3`",
        ("audit", "panda", "--cell", "{c_type_number}"),
        ("type must be one of", "got 3"),
    ),
    Line(
        "cell-type-table",
        "a cell obstacle of `type = { box = 1 }` (a table)",
        ("audit", "panda", "--cell", "{c_type_table}"),
        ("type must be one of", "{'box': 1}"),
    ),
    Line(
        "cell-type-empty",
        'a cell obstacle of `type = ""`',
        ("audit", "panda", "--cell", "{c_type_empty}"),
        ("type must be one of", "got ''"),
    ),
    Line(
        "limit-margin-exactly-half",
        "--limit-margin exactly half the smallest joint range (no room at all)",
        (
            *("optimize", "--urdf", "{good}", "--effort", "0.05", "--no-collisions"),
            "--limit-margin",
            "2",
            "--out",
            "{out}",
        ),
        ("leaves no room for j1", "half of it: 2"),
    ),
    Line(
        "synthesize-reach-huge",
        "synthesize --reach 1e300",
        ("synthesize", "--task", "planar", "--joints", "3", "--reach", "1e300", "--out", "{out}/a"),
        ("the reach 1e+300 m is outside",),
    ),
    Line(
        "synthesize-min-link-tiny",
        "synthesize --min-link 1e-300",
        (
            "synthesize",
            "--task",
            "planar",
            "--joints",
            "3",
            "--min-link",
            "1e-300",
            "--out",
            "{out}/a",
        ),
        ("the min_link 1e-300 m is outside",),
    ),
    Line(
        "mjcf-undefined-mesh",
        "an MJCF geom naming a mesh its assets do not define, in `show`",
        ("show", "--mjcf", "{mj_undefined}", *SHOW_HTML),
        ("names mesh 'nothere'", "no <mesh>"),
    ),
    Lib(
        "load-arm-int",
        "ftarm.load_arm(123)",
        lambda fx: ftarm.load_arm(123),  # type: ignore[arg-type]
        ftarm.InvalidInputError,
        ("registry name or the path", "int 123"),
        what="a robot that is neither a name nor a path",
    ),
    Lib(
        "load-arm-none",
        "ftarm.load_arm(None)",
        lambda fx: ftarm.load_arm(None),  # type: ignore[arg-type]
        ftarm.InvalidInputError,
        ("registry name or the path", "NoneType None"),
        what="no robot at all",
    ),
    Lib(
        "load-arm-bytes",
        "ftarm.load_arm(b'panda')",
        lambda fx: ftarm.load_arm(b"panda"),  # type: ignore[arg-type]
        ftarm.InvalidInputError,
        ("registry name or the path", "bytes b'panda'"),
        what="a robot name as bytes",
    ),
    Lib(
        "load-arm-list",
        "ftarm.load_arm(['panda'])",
        lambda fx: ftarm.load_arm(["panda"]),  # type: ignore[arg-type]
        ftarm.InvalidInputError,
        ("registry name or the path", "list ['panda']"),
        what="a list of robot names",
    ),
    Line(
        "seed-negative-audit",
        "a negative seed (audit)",
        ("audit", P3, "--samples", "4", "--seed", "-1"),
        ("--seed", "x>=0"),
    ),
    Line(
        "seed-negative-optimize",
        "a negative seed (optimize)",
        ("optimize", P3, "--effort", "0.05", "--seed", "-1"),
        ("--seed", "x>=0"),
    ),
    Line(
        "seed-negative-design",
        "a negative seed (design)",
        ("design", "2", "3", "--seed", "-1"),
        ("--seed", "x>=0"),
    ),
    Lib(
        "seed-negative-library",
        "ftarm.givens_design(2, 3, seed=-1)",
        lambda fx: ftarm.givens_design(2, 3, seed=-1),
        ftarm.InvalidInputError,
        ("seed", "non-negative integer"),
        what="a negative seed (library)",
    ),
    Bad(
        "urdf-dev-zero",
        "--urdf /dev/zero (a device: never read)",
        ("--urdf", "/dev/zero"),
        ("/dev/zero", "device"),
    ),
    Bad(
        "urdf-sparse",
        "--urdf a 5 GiB sparse file (refused by its size, before it is read)",
        ("--urdf", "{sparse}"),
        ("5.0 GiB", "64.0 MiB"),
        commands=("audit", "lock"),
    ),
    Line(
        "trajectory-dev-zero",
        "--trajectory /dev/zero",
        ("audit", P3, "--trajectory", "/dev/zero"),
        ("/dev/zero", "device"),
    ),
    Line(
        "trajectory-sparse",
        "--trajectory a 5 GiB sparse file",
        ("audit", P3, "--trajectory", "{t_sparse}"),
        ("5.0 GiB", "over the"),
    ),
    Line(
        "trajectory-field-limit",
        "a CSV cell over the csv module's field limit (200,000 digits)",
        ("audit", P3, "--trajectory", "{t_field}"),
        ("line 2", "field limit"),
    ),
    Line(
        "trajectory-nul-bytes",
        "a CSV with NUL bytes",
        ("audit", P3, "--trajectory", "{t_nul}"),
        ("NUL",),
    ),
    Line(
        "output-name-too-long",
        "--out a file name of 300 bytes (the file system allows 255)",
        ("lock", P3, "--joint", "joint1", "--at", "0", "--out", f"{{out}}/{LONG}.urdf"),
        ("305 bytes", "255", "shorter name"),
    ),
    Line(
        "output-folder-name-too-long",
        "--out a folder whose name is 300 bytes",
        ("audit", P3, "--samples", "4", "--out", f"{{out}}/{LONG}/sub"),
        ("cannot create the output folder", "shorter name|too long"),
    ),
    Line(
        "full-disk",
        "the disk fills up while the locked URDF is written (ENOSPC, simulated)",
        ("lock", P3, "--joint", "joint1", "--at", "0", "--out", "{out}/locked.urdf"),
        ("cannot write", "No space left on device", "free some space"),
        setup=full_disk,
    ),
    Proc(
        "file-size-limit",
        "A real process under a 200 kB file-size limit (RLIMIT_FSIZE: EFBIG, a real OS error) "
        "writing a workspace CSV into a new folder",
        "python -m ftarm audit panda --samples 100000 --out new",
        file_size_limit,
    ),
    Line(
        "atlas-check-folder",
        "atlas --check where atlas.md is a folder",
        ("atlas", "--check", "--robots", P3, "--out", "{a_folder}"),
        ("atlas.md is a folder",),
    ),
    Line(
        "atlas-check-not-utf8",
        "atlas --check of a page that is not UTF-8",
        ("atlas", "--check", "--robots", P3, "--out", "{a_latin1}"),
        ("not UTF-8", "ftarm atlas --force"),
    ),
    Line(
        "lock-superscript-digit",
        "show --lock ² (a Unicode digit where a joint number goes)",
        ("show", P3, "--lock", "²", "--html", "{out}/show.html"),
        ("'²' is not a joint",),
    ),
    Line(
        "lock-arabic-indic-digit",
        "show --lock ٣ (an Arabic-Indic 3: a digit, not an ASCII one)",
        ("show", P3, "--lock", "٣", "--html", "{out}/show.html"),
        ("'٣' is not a joint",),
    ),
    Line(
        "samples-scientific",
        "--samples 1e12 (not an integer)",
        ("audit", P3, "--samples", "1e12"),
        ("--samples", "not a valid integer"),
    ),
    Line(
        "samples-over-cap",
        "--samples 1000000000000 (22 TiB of results)",
        ("audit", P3, "--samples", "1000000000000"),
        ("over the cap", "--max-samples"),
    ),
    Lib(
        "samples-over-cap-library",
        "ftarm.audit_workspace(ftarm.load_arm('planar_3r'), 10**12)",
        lambda fx: ftarm.audit_workspace(ftarm.load_arm(P3), 10**12),
        ftarm.InvalidInputError,
        ("over the cap", "max_samples"),
        what="a workspace audit over the cap (library: a SizeLimitError)",
    ),
    Line(
        "design-over-cap",
        "design 100000 100001 (an n x n matrix of 74.5 GiB)",
        ("design", "100000", "100001"),
        ("over the cap", "--max-joints"),
    ),
    Line(
        "effort-over-cap",
        "optimize --effort 1e300",
        ("optimize", P3, "--effort", "1e300"),
        ("--effort", "cap of 86400"),
    ),
    Line(
        "out-of-memory",
        "an allocation that fails anyway (simulated MemoryError in the batch Jacobians)",
        ("audit", P3, "--trajectory", "{t_good}"),
        ("not enough memory", "ask for less"),
        setup=run_out_of_memory,
    ),
    Line(
        "out-of-memory-map",
        "a map of 8e7 cubes (--max-cells raised) whose per-cell arrays do not fit (simulated "
        "MemoryError where they are allocated)",
        (
            "map",
            P3,
            "--region",
            "-1:1,-1:1,-0.01:0.01",
            "--cube-size",
            "0.001",
            "--max-cells",
            "100000000",
            "--no-collisions",
            "--out",
            "{out}",
        ),
        ("the map's 8e+07 cells x 5 poses of 3 joints", "about 15.6 GB", "--cube-size"),
        setup=map_out_of_memory,
    ),
    Line(
        "out-of-memory-audit",
        "a workspace audit of 4e7 poses whose result arrays do not fit (simulated MemoryError "
        "where they are allocated)",
        ("audit", P3, "--samples", "40000000"),
        ("the workspace audit's results: 4e+07 poses x 25 bytes", "about 1 GB", "--samples"),
        setup=audit_out_of_memory,
        progress=("planar_3r: auditing 40000000 poses",),
    ),
    Line(
        "out-of-memory-map-chunk",
        "a map whose first sampling chunk runs out of memory beside its per-cell arrays "
        "(simulated MemoryError in the chunk)",
        (
            "map",
            P3,
            "--region",
            "-1:1,-1:1,-0.01:0.01",
            "--cube-size",
            "0.01",
            "--samples",
            "1000",
            "--no-collisions",
            "--out",
            "{out}",
        ),
        (
            "not enough memory for chunk 0 (poses 0-999) beside the map's 8e+04 cells",
            "about 15.6 MB",
            "--cube-size",
        ),
        setup=chunk_out_of_memory("ftarm.workmap", "sample_chunk"),
    ),
    Line(
        "out-of-memory-audit-chunk",
        "a workspace audit whose first chunk runs out of memory beside its results "
        "(simulated MemoryError in the chunk)",
        ("audit", P3, "--samples", "1000"),
        (
            "not enough memory for chunk 0 (poses 0-999) beside the workspace audit's results",
            "--samples",
        ),
        setup=chunk_out_of_memory("ftarm.audit.audit", "workspace_chunk"),
        progress=("planar_3r: auditing 1000 poses",),
    ),
    Line(
        "out-of-memory-reach-grids",
        "reach whose chunk's lock-angle grids do not fit (simulated MemoryError where they "
        "are laid out)",
        (
            "reach",
            P3,
            "--region",
            "0.5:0.7,0:0.2",
            "--cube-size",
            "0.1",
            "--angles",
            "900",
            "--no-collisions",
            "--out",
            "{out}",
        ),
        ("a chunk's lock-angle grids: 4 targets x 3 joints x 900 lock angles", "--angles"),
        setup=chunk_out_of_memory("ftarm.failure.reach", "_grid_lines"),
        progress=("planar_3r: 4 targets",),
    ),
    Line(
        "out-of-memory-reach-centres",
        "reach --region of 4e6 cubes (--max-cells raised) whose centres do not fit "
        "(simulated MemoryError where they are laid out)",
        (
            "reach",
            P3,
            "--region",
            "-1:1,-1:1",
            "--cube-size",
            "0.001",
            "--max-cells",
            "10000000",
            "--no-collisions",
            "--out",
            "{out}",
        ),
        ("the 4e+06 cell centres of the region", "about 224 MB", "--cube-size", "--region"),
        setup=centres_out_of_memory,
    ),
    Line(
        "mesh-missing",
        "a mesh that does not exist (in the URDF's folder)",
        _show("m_missing"),
        ("nowhere.stl", "does not exist"),
    ),
    Line(
        "mesh-not-a-mesh",
        "a mesh file that is not a mesh (a text file named .stl)",
        _show("m_not_mesh"),
        ("cannot load the meshes",),
    ),
    Line(
        "mesh-folder",
        "a mesh filename that is a folder",
        _show("m_folder"),
        ("not a regular file",),
    ),
]


# --------------------------------------------------------------------------------------------
# 3. Multi-line output from Pinocchio's URDF parser
# --------------------------------------------------------------------------------------------


def _urdf(name: str, what: str, keywords: tuple[str, ...]) -> Bad:
    return Bad(
        name.removeprefix("s_").replace("_", "-"), what, ("--urdf", "{" + name + "}"), keywords
    )


NATIVE: list[Case] = [
    _urdf("s_no_limit", "a revolute joint without <limit>", ("'j3'", "no <limit>")),
    _urdf("s_two_joints", "two joints with one name", ("two joints 'j3'",)),
    _urdf("s_two_links", "two links with one name", ("two links 'l2'",)),
    _urdf("s_nan_origin", "an origin of NaN", ("origin xyz", "'j3'", "finite")),
    _urdf("s_inf_limit", "a limit of -inf", ("lower limit", "'j3'", "finite")),
    _urdf("s_two_parents", "a link that is the child of two joints", ("'l2'", "two joints")),
    _urdf("s_cycle", "joints that form a cycle", ("cycle",)),
    _urdf("s_two_roots", "a loose link (two roots)", ("2 root links", "loose")),
    _urdf("s_nested", "elements nested 500 deep", ("nests elements",)),
    _urdf(
        "s_deep_chain",
        f"a chain of {MAX_TREE_DEPTH + 5} joints (Pinocchio's parser overflows its stack)",
        (f"more than {MAX_TREE_DEPTH} joints",),
    ),
    _urdf("s_bad_type", "a joint type that does not exist (hinge)", ("'hinge'", "revolute")),
    _urdf("s_axis_two", "an axis of two numbers", ("axis", "3 finite numbers")),
    _urdf("s_missing_child", "a joint whose child link does not exist", ("'nowhere'",)),
    _urdf("s_mimic_unknown", "a mimic of a joint that does not exist", ("'nobody'",)),
    _urdf("s_no_effort", "a <limit> without effort", ("no effort",)),
    _urdf(
        "s_bad_mass",
        "an inertial mass that is not a number (only Pinocchio's parser finds it: its own "
        "lines are caught on file descriptors 1 and 2)",
        ("mass [abc] is not a float",),
    ),
    Proc(
        "process-duplicate-joint",
        "A real process: two joints with one name (stderr is exactly one line)",
        "python -m ftarm audit --urdf <tmp>/s_two_joints.urdf",
        refused_process(("audit", "--urdf", "{s_two_joints}"), 2, ("two joints 'j3'",)),
    ),
    Proc(
        "process-pinocchio-only",
        "A real process: the bad mass, which only Pinocchio's parser reports",
        "python -m ftarm audit --urdf <tmp>/s_bad_mass.urdf",
        refused_process(("audit", "--urdf", "{s_bad_mass}"), 2, ("mass [abc] is not a float",)),
    ),
]


# --------------------------------------------------------------------------------------------
# Running on a cluster
# --------------------------------------------------------------------------------------------


def check_scheduler_silent(fx: Fixtures, work: Path) -> None:
    """A port that never speaks Dask: one line, status 1."""
    with silent_server() as port:
        argv = ["audit", "panda", "--samples", "100", "--scheduler", f"tcp://127.0.0.1:{port}"]
        status, out, err = call_main(argv)
    lines = [line for line in err.splitlines() if line.strip()]
    assert status == 1 and out == "", (status, out, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    assert_keywords(lines[0], ("cannot reach the Dask scheduler", "no Dask handshake"))


@contextlib.contextmanager
def silent_server() -> Iterator[int]:
    """A TCP server on a free loopback port that accepts connections and says nothing."""
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held: list[socket.socket] = []

    def accept() -> None:
        with contextlib.suppress(OSError):
            while True:
                held.append(server.accept()[0])

    threading.Thread(target=accept, daemon=True).start()
    try:
        yield int(server.getsockname()[1])
    finally:
        server.close()
        for conn in held:
            conn.close()


def without_distributed(fx: Fixtures, stack: contextlib.ExitStack) -> None:
    """Make ``import distributed`` fail, as without the ``distributed`` extra."""
    stack.enter_context(mock.patch.dict(sys.modules, {"distributed": None}))


def check_workers_capped(fx: Fixtures, work: Path) -> None:
    """--workers 1000 on this machine starts WORKERS_PER_CORE per core at most, with a note."""
    from ftarm.executor import WORKERS_PER_CORE, DaskExecutor, max_local_workers

    cap = max_local_workers()
    assert cap == WORKERS_PER_CORE * (os.cpu_count() or 1)
    started: list[int] = []
    notes: list[str] = []

    class Cluster:
        def __init__(self, *, n_workers: int, **kwargs: object) -> None:
            started.append(n_workers)
            raise RuntimeError("no cluster in this test")

    fake = mock.Mock(LocalCluster=Cluster)
    with (
        mock.patch("ftarm.executor._import_distributed", return_value=fake),
        contextlib.suppress(Exception),
    ):
        DaskExecutor.local(1000 * cap, notes=notes.append)
    assert started == [cap], started
    assert notes and notes[0].endswith(f"starting {cap}") and len(notes[0].splitlines()) == 1


def check_local_cluster_http_pages(fx: Fixtures, work: Path) -> None:
    """A local cluster's scheduler serves /health and /metrics, and no /info, /json or static
    page (Dask's defaults show the workers, their logs and the tasks to any local user)."""
    import urllib.error
    import urllib.request

    from ftarm.executor import DaskExecutor

    def status(url: str) -> int:
        try:
            with urllib.request.urlopen(url, timeout=300) as response:  # a hang guard
                return int(response.status)
        except urllib.error.HTTPError as err:
            return int(err.code)

    with DaskExecutor.local(1) as ex:
        base = f"http://127.0.0.1:{ex.cluster.scheduler.http_server.port}"
        assert status(base + "/health") == 200 and status(base + "/metrics") == 200
        for page in ("/info/main/workers.html", "/info/main/logs.html", "/json/identity.json"):
            assert status(base + page) == 404, page
        assert status(base + "/statics/") == 404


CLUSTER: list[Case] = [
    Check(
        "local-cluster-http-pages",
        "the pages of a local cluster's scheduler (`--workers N`), which any user of the "
        "machine can open on its loopback port",
        "serves `/health` and `/metrics` only: Dask's `/info` pages (workers, logs, tasks), "
        "`/json` and static files are not served (404), as docs/scaling.md says",
        check_local_cluster_http_pages,
    ),
    Check(
        "workers-capped",
        "`DaskExecutor.local(1000 * CAP)` (the library: more worker processes than the "
        "machine's cores can use; the command line refuses them, see `workers-over-cap`)",
        "starts at most 4 per core, with a one-line note (`N workers is over CAP (4 per core on "
        "this machine); starting CAP`), unless `max_workers` says more",
        check_workers_capped,
    ),
    Line(
        "workers-over-cap",
        "`audit --samples 10 --workers 100000` (more worker processes than 4 per core)",
        ("audit", "panda", "--samples", "10", "--workers", "100000"),
        ("--workers 100000 is over the cap", "worker processes", "raise --max-workers"),
    ),
    Line(
        "workers-and-scheduler",
        "--workers with --scheduler",
        ("audit", "panda", "--samples", "10", "--workers", "2", "--scheduler", "tcp://x:1"),
        ("not both",),
    ),
    Line(
        "workers-without-samples",
        "--workers without --samples",
        ("audit", "panda", "--workers", "2"),
        ("go with --samples",),
    ),
    Line(
        "workers-zero",
        "--workers 0",
        ("audit", "panda", "--samples", "10", "--workers", "0"),
        ("--workers",),
    ),
    Line(
        "scheduler-ucx",
        "--scheduler ucx://... (a scheme ftarm does not connect over)",
        ("audit", "panda", "--samples", "100", "--scheduler", "ucx://127.0.0.1:1"),
        ("uses ucx://", "tcp:// or tls:// only"),
    ),
    Line(
        "scheduler-no-host",
        "--scheduler tcp:// (no host: Dask timed out after 20 s, then printed a traceback)",
        ("audit", "panda", "--samples", "100", "--scheduler", "tcp://"),
        ("is not HOST:PORT", "tcp://HOST:PORT", "1 to 65535"),
    ),
    Line(
        "scheduler-port-not-a-number",
        "--scheduler tcp://127.0.0.1:notaport",
        ("audit", "panda", "--samples", "100", "--scheduler", "tcp://127.0.0.1:notaport"),
        ("is not HOST:PORT", "tcp://HOST:PORT", "1 to 65535"),
    ),
    Line(
        "scheduler-ipv6-unclosed",
        "--scheduler tcp://[::1 (an unclosed IPv6 bracket)",
        ("audit", "panda", "--samples", "100", "--scheduler", "tcp://[::1"),
        ("is not HOST:PORT", "tcp://HOST:PORT", "1 to 65535"),
    ),
    Line(
        "scheduler-port-out-of-range",
        "--scheduler tcp://127.0.0.1:70000",
        ("audit", "panda", "--samples", "100", "--scheduler", "tcp://127.0.0.1:70000"),
        ("is not HOST:PORT", "tcp://HOST:PORT", "1 to 65535"),
    ),
    Line(
        "scheduler-path",
        "--scheduler tcp://127.0.0.1:8786/status (a path after the port)",
        ("audit", "panda", "--samples", "100", "--scheduler", "tcp://127.0.0.1:8786/status"),
        ("is not HOST:PORT", "tcp://HOST:PORT", "1 to 65535"),
    ),
    Line(
        "scheduler-tls-unconfigured",
        "--scheduler tls://... without Dask's TLS configuration",
        ("audit", "panda", "--samples", "100", "--scheduler", "tls://127.0.0.1:1"),
        ("no TLS configuration", "tcp://"),
        setup=lambda fx, stack: stack.enter_context(
            __import__("dask").config.set({"distributed.comm.tls.ca-file": None})
        ),
    ),
    Check(
        "scheduler-speaks-http",
        "A `--scheduler` port that accepts connections but never speaks Dask (as an HTTP "
        "server's port)",
        "gives one line, `cannot reach the Dask scheduler at tcp://127.0.0.1:PORT within 10 s "
        "(no Dask handshake)`, status 1, after the connection timeout plus one second at most "
        "(the client connects in a daemon thread; the failed client's `__del__` traceback is "
        "silenced)",
        check_scheduler_silent,
    ),
    Line(
        "scheduler-unreachable",
        "a scheduler that does not answer (after 10 s; not an input error: status 1)",
        ("audit", "panda", "--samples", "100", "--scheduler", "tcp://127.0.0.1:9"),
        ("cannot reach the Dask scheduler at tcp://127.0.0.1:9",),
        status=1,
    ),
    Line(
        "workers-without-the-extra",
        "--workers without the distributed extra (status 1)",
        ("audit", "panda", "--samples", "100", "--workers", "2"),
        ('pip install "ftarm[distributed]"',),
        status=1,
        setup=without_distributed,
    ),
]


# --------------------------------------------------------------------------------------------
# 5. Signals and processes
# --------------------------------------------------------------------------------------------

#: The signals that stop a run.
STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}

# The child resets what it inherited before it becomes ftarm: dispositions (a shell's
# background job ignores SIGINT) and the signal mask, which survives exec (a parent that
# blocks SIGINT would otherwise block it in ftarm too; preexec_fn is not safe with threads).
_RESET = (
    "import os, signal, sys\n"
    "stop = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}\n"
    "for s in stop: signal.signal(s, signal.SIG_DFL)\n"
    "signal.pthread_sigmask(signal.SIG_UNBLOCK, stop)\n"
    "os.execv(sys.executable, [sys.executable, '-m', 'ftarm', *sys.argv[1:]])\n"
)


@contextlib.contextmanager
def stop_signals_blocked() -> Iterator[None]:
    """Block the stop signals in this thread while a child starts, as some CI runners do."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def spawn(*argv: str, cwd: Path, stdout: Any = subprocess.DEVNULL) -> subprocess.Popen[str]:
    """Start ``python -m ftarm ARGV`` from a parent that blocks the stop signals.

    The child must get every signal all the same (see ``_RESET``); stderr goes to
    ``cwd/stderr.txt``.
    """
    with stop_signals_blocked(), (cwd / "stderr.txt").open("w") as err:
        return subprocess.Popen(
            [sys.executable, "-c", _RESET, *argv],
            cwd=cwd,
            stdout=stdout,
            stderr=err,
            text=True,
            env={**os.environ, "PYTHONWARNINGS": "ignore"},
        )


#: Guards against a hang only: no case depends on how long anything takes.
HANG = 600


def _wait_for(condition: Callable[[], bool], proc: subprocess.Popen[str], what: str) -> None:
    import time

    deadline = time.monotonic() + HANG
    while not condition():
        assert proc.poll() is None, f"ftarm ended ({proc.returncode}) before {what}"
        assert time.monotonic() < deadline, f"no {what} after {HANG} s"
        time.sleep(0.05)


def _stopped(proc: subprocess.Popen[str], work: Path, sig: int) -> Outcome:
    """The outcome of a run stopped by ``sig``: one line, status 128 + sig (or killed)."""
    try:
        proc.wait(HANG)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = (work / "stderr.txt").read_text()
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
        return Outcome(128 + sig, "")
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err, err
    assert proc.returncode == 128 + sig, (proc.returncode, err)
    return Outcome(proc.returncode, " ".join(lines[-1].removeprefix("ftarm: error: ").split()))


def signal_audit(sig: int) -> Callable[[Fixtures, Path], Outcome]:
    """A workspace audit writing a large CSV into a new folder, stopped by ``sig``."""

    def run(fx: Fixtures, work: Path) -> Outcome:
        out = work / "new"
        proc = spawn("audit", "panda", "--samples", "3000000", "--out", "new", cwd=work)

        def writing() -> bool:
            parts = list(out.glob(".*.part")) if out.exists() else []
            return bool(parts) and parts[0].stat().st_size > 100_000

        try:
            _wait_for(writing, proc, "CSV being written")
            os.kill(proc.pid, sig)
        finally:
            outcome = _stopped(proc, work, sig)
        assert not (out / "panda_workspace.csv").exists()
        assert not (out / "panda_workspace.png").exists()
        if sig != signal.SIGKILL:  # cleaned up: no temporary file, not even the folder
            assert not out.exists(), list(out.iterdir())
            lines = [x for x in (work / "stderr.txt").read_text().splitlines() if x.strip()]
            assert lines[-1].startswith("ftarm: error: "), lines
        return outcome

    return run


#: The map's sampling stage is chunks of 65,536 poses, each one compiled call of about a
#: second that tips, Jacobians and measures every pose; the run below is this many chunks long.
MAP_CHUNKS = 64


def _sampling(work: Path, proc: subprocess.Popen[str]) -> bool:
    """Wait until the map has finished its first chunk of samples and is inside the next ones
    (its progress line gives the estimate then); False if it ended first."""
    import time

    deadline = time.monotonic() + HANG  # a guard against a hang, not a timing assumption
    while "sampling poses: estimated" not in (work / "stderr.txt").read_text():
        if proc.poll() is not None:
            return False
        assert time.monotonic() < deadline, "the map never started sampling"
        time.sleep(0.05)
    return proc.poll() is None


def signal_map_in_kernels(sig: int) -> Callable[[Fixtures, Path], Outcome]:
    """A real map whose time is nearly all inside numba calls, stopped by a real ``sig``.

    numba's dispatcher turns the handler's exception into ``SystemError: ... returned a result
    with an exception set`` (a chunk failure, status 1, before the fix). A run that ended
    before the signal is retried four times longer, so the outcome never depends on timing.
    """

    def run(fx: Fixtures, work: Path) -> Outcome:
        samples = MAP_CHUNKS << 16
        for _ in range(3):
            folder = work / f"samples-{samples}"
            folder.mkdir()
            argv = ("map", "panda", "--task", "position", "--no-collisions", "--cube-size")
            proc = spawn(*argv, "0.2", "--samples", str(samples), "--out", "out", cwd=folder)
            ready = False
            try:
                ready = _sampling(folder, proc)
                if ready:
                    os.kill(proc.pid, sig)
            finally:
                if ready or proc.poll() is None:
                    outcome = _stopped(proc, folder, sig)
            if ready:
                break
            assert proc.returncode == 0, (folder / "stderr.txt").read_text()
            samples *= 4
        else:
            raise AssertionError("every map ended before the signal")
        lines = [x for x in (folder / "stderr.txt").read_text().splitlines() if x.strip()]
        progress = ("panda: sampling poses", "ftarm: compiling kernels", "ftarm: compiled in")
        assert all(x.startswith(progress) for x in lines[:-1]), lines  # one line besides
        name = signal.Signals(sig).name
        assert lines[-1] == (
            "ftarm: error: interrupted"
            if sig == signal.SIGINT
            else f"ftarm: error: stopped by {name}"
        ), lines
        assert not (folder / "out").exists()
        return outcome

    return run


def _servers(pid: int) -> list[Any]:
    import psutil

    return [
        c
        for c in psutil.Process(pid).children()
        if any("LoopbackBridge" in part for part in c.cmdline())
    ]


def signal_show(sig: int) -> Callable[[Fixtures, Path], Outcome]:
    """A live ``ftarm show``, stopped by ``sig``: its meshcat server must end too."""

    def run(fx: Fixtures, work: Path) -> Outcome:
        import psutil

        proc = spawn("show", P3, "--lock", "1", cwd=work, stdout=subprocess.PIPE)
        assert proc.stdout is not None
        try:
            for line in proc.stdout:  # the command prints the URL once the server is up
                if "meshcat is serving" in line:
                    break
            else:
                raise AssertionError("ftarm show never served")
            (server,) = _servers(proc.pid)
            os.kill(proc.pid, sig)
        finally:
            outcome = _stopped(proc, work, sig)
            proc.stdout.close()
        with contextlib.suppress(psutil.NoSuchProcess):
            server.wait(HANG)  # gone, not re-parented to init and still listening
        assert not server.is_running() or server.status() == psutil.STATUS_ZOMBIE
        return outcome

    return run


def stop_in_kernel(signum: int, *, recorded_only: bool = False) -> Setup:
    """A stop signal that lands inside a compiled call of the first chunk of a sweep.

    The real handler runs (``signal.raise_signal``); what it raises comes out of the call as
    numba's dispatcher gives it: ``SystemError: ... returned a result with an exception set``,
    caused by the stop, or (``recorded_only``) with the stop lost, only recorded.
    """

    @contextlib.contextmanager
    def broken() -> Iterator[None]:
        if signal.getsignal(signum) in (signal.SIG_DFL, signal.SIG_IGN):
            raise AssertionError("the run did not install its stop handler")
        text = "CPUDispatcher(<function chain_tip_poses>) returned a result with an exception set"
        try:
            signal.raise_signal(signum)
        except BaseException as stop:
            if not recorded_only:
                raise SystemError(text) from stop
        raise SystemError(text)
        yield  # pragma: no cover

    def setup(fx: Fixtures, stack: contextlib.ExitStack) -> None:
        stack.enter_context(terminal_dispositions())  # also under nohup, or run with '&'
        stack.enter_context(mock.patch("ftarm.executor.one_blas_thread", broken))

    return setup


# A real ftarm process that gets SIGTERM from itself right after main() returned: the files are
# published, and the default action would kill it before it exits.
_LATE_STOP = (
    "import os, signal, sys\n"
    "from ftarm.cli import main\n"
    "status = main()\n"
    "os.kill(os.getpid(), signal.SIGTERM)\n"
    "sys.exit(status)\n"
)


def check_late_stop(fx: Fixtures, work: Path) -> None:
    """SIGTERM after the run published its files: the process still exits 0, the files whole."""
    dest = work / "out" / "locked.urdf"
    argv = ["lock", P3, "--joint", "joint1", "--at", "0", "--out", str(dest)]
    done = subprocess.run(
        [sys.executable, "-c", _LATE_STOP, *argv],
        capture_output=True,
        text=True,
        cwd=work,
        timeout=300,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    assert done.returncode == 0, (done.returncode, done.stderr)
    assert done.stderr == "", done.stderr
    assert dest.read_text(encoding="utf-8").rstrip().endswith("</robot>")


STOP_MAP = (
    "map",
    "panda",
    "--task",
    "position",
    "--no-collisions",
    "--region",
    "0.3:0.5,-0.1:0.1,0.3:0.5",
    "--cube-size",
    "0.1",
    "--samples",
    "256",
    "--out",
    "{out}",
)
STOP_SYNTH = ("synthesize", "--task", "planar", "--joints", "4", "--out", "{out}/arm")

SIGNALS: list[Case] = [
    Line(
        "sigterm-in-kernel-map",
        "SIGTERM inside a compiled call of the map's sweep (SystemError from numba)",
        STOP_MAP,
        ("stopped by SIGTERM",),
        status=143,
        setup=stop_in_kernel(signal.SIGTERM),
        progress=("panda: sampling poses", "panda: climbing in every cell"),
    ),
    Line(
        "sigint-in-kernel-map",
        "Ctrl-C inside a compiled call of the map's sweep",
        STOP_MAP,
        ("interrupted",),
        status=130,
        setup=stop_in_kernel(signal.SIGINT),
        progress=("panda: sampling poses", "panda: climbing in every cell"),
    ),
    Line(
        "sigterm-lost-in-kernel-reach",
        "SIGTERM inside a compiled call of reach, the stop lost (only the handler's record)",
        ("reach", "panda", "--targets", "{r_good}", "--out", "{out}"),
        ("stopped by SIGTERM",),
        status=143,
        setup=stop_in_kernel(signal.SIGTERM, recorded_only=True),
        progress=("panda: 1 targets",),
    ),
    Check(
        "sigterm-after-publishing",
        "SIGTERM to a real ftarm process right after its run published its files",
        "does not kill it with the default action: the handler stays until the process exits "
        "(it records the late stop), the exit status is 0 and the files are whole",
        check_late_stop,
    ),
    Line(
        "sighup-in-kernel-synthesize",
        "SIGHUP inside a compiled call of synthesize",
        STOP_SYNTH,
        ("stopped by SIGHUP",),
        status=129,
        setup=stop_in_kernel(signal.SIGHUP),
    ),
    *[
        Proc(
            f"{name.lower()}-map-in-kernels",
            f"a real {name} to a map whose time is nearly all inside compiled (numba) calls, "
            "once its first chunk is done",
            "python -m ftarm map panda --task position --no-collisions --cube-size 0.2 "
            "--samples 4194304 --out out",
            signal_map_in_kernels(getattr(signal, name)),
        )
        for name in ("SIGINT", "SIGTERM")
    ],
    *[
        Proc(
            f"{name.lower()}-workspace-audit",
            f"{name} while a workspace audit writes its CSV into a new folder",
            "python -m ftarm audit panda --samples 3000000 --out new",
            signal_audit(getattr(signal, name)),
        )
        for name in ("SIGINT", "SIGTERM", "SIGHUP")
    ],
    Proc(
        "sigkill-workspace-audit",
        "SIGKILL while a workspace audit writes its CSV (nothing can clean up)",
        "python -m ftarm audit panda --samples 3000000 --out new",
        signal_audit(signal.SIGKILL),
    ),
    *[
        Proc(
            f"{name.lower()}-live-show",
            f"{name} to a live `ftarm show` (its meshcat server must stop too)",
            "python -m ftarm show planar_3r --lock 1",
            signal_show(getattr(signal, name)),
        )
        for name in ("SIGINT", "SIGTERM", "SIGHUP", "SIGKILL")
    ],
]


# --------------------------------------------------------------------------------------------
# 6. Races and clobbering
# --------------------------------------------------------------------------------------------


def check_race_in_process(fx: Fixtures, work: Path) -> None:
    """Another run writes the CSV after this run's checks: this run refuses, writes nothing."""
    from reliability_kit import chdir

    import ftarm.audit.audit

    real = ftarm.audit.audit.audit_workspace
    csv = work / "out" / "planar_3r_workspace.csv"

    def meanwhile(*args: Any, **kwargs: Any) -> Any:
        csv.write_text("another run's\n")
        return real(*args, **kwargs)

    argv = ["audit", P3, "--samples", "8", "--out", str(work / "out")]
    with mock.patch.object(ftarm.audit.audit, "audit_workspace", meanwhile), chdir(work):
        status, out, err = call_main(argv)
    # The work was done (its progress line was shown), but nothing is printed about it.
    assert status == 2 and out == "" and "Traceback" not in err, err
    line = err.splitlines()[-1]
    assert_keywords(line, ("ftarm: error: ", "planar_3r_workspace.csv exists", "--force"))
    assert csv.read_text() == "another run's\n"
    assert sorted(p.name for p in (work / "out").iterdir()) == ["planar_3r_workspace.csv"]


def check_race_processes(fx: Fixtures, work: Path) -> None:
    """Two real runs write the same outputs at once: one wins whole, the other refuses."""
    argv = ("audit", P3, "--samples", "20000", "--out", "out")
    runs = {}
    for seed in ("1", "2"):
        folder = work / f"run{seed}"
        folder.mkdir()
        runs[seed] = (folder, spawn(*argv[:-1], str(work / "out"), "--seed", seed, cwd=folder))
    status = {seed: proc.wait(HANG) for seed, (_, proc) in runs.items()}
    assert sorted(status.values()) == [0, 2], status
    winner = next(seed for seed, s in status.items() if s == 0)
    loser = next(seed for seed, s in status.items() if s == 2)
    said = (runs[loser][0] / "stderr.txt").read_text()
    assert "exists; pass --force" in said, said
    reference = work / "reference"
    reference.mkdir()
    done = ftarm_process(*argv[:-1], str(reference), "--seed", winner, cwd=reference)
    assert done.returncode == 0, done.stderr
    for name in ("planar_3r_workspace.csv", "planar_3r_workspace.png"):
        assert (work / "out" / name).exists()
    csv = "planar_3r_workspace.csv"
    assert (work / "out" / csv).read_bytes() == (reference / csv).read_bytes()
    assert not list((work / "out").glob(".*.part"))


def _lock_to(dest: Path, *extra: str) -> tuple[list[str], tuple[int, str, str]]:
    argv = [*LOCK, str(dest), *extra]
    return argv, call_main(argv)


def check_not_regular(fx: Fixtures, work: Path) -> None:
    """--force never replaces a device, a symbolic link, a FIFO or a folder."""
    target = work / "target.urdf"
    target.write_text("kept\n")
    link = work / "link.urdf"
    link.symlink_to(target)
    fifo = work / "fifo.urdf"
    os.mkfifo(fifo)
    for dest in (Path(os.devnull), link, fifo, work / "out"):
        for extra in ((), ("--force",)):
            argv, (status, out, err) = _lock_to(dest, *extra)
            line = message_line(argv, status, out, err, 2)
            assert_keywords(line, ("not a regular file|is a folder|directory",))
    assert Path(os.devnull).is_char_device()
    assert link.is_symlink() and target.read_text() == "kept\n"
    assert fifo.is_fifo()
    assert sorted(p.name for p in work.iterdir()) == [
        "fifo.urdf",
        "link.urdf",
        "out",
        "target.urdf",
    ]


RACES: list[Case] = [
    Line(
        "force-onto-dev-null",
        "`--out /dev/null --force`: a device",
        ("lock", P3, "--joint", "joint1", "--at", "0", "--out", os.devnull, "--force"),
        ("/dev/null", "not a regular file"),
    ),
    Check(
        "force-never-replaces-non-files",
        "`--out` a device (`/dev/null`), a symbolic link, a FIFO or a folder, with and without "
        "`--force`",
        "refused (`… is a device, FIFO or socket, not a regular file; ftarm never replaces one "
        "(not even with --force)`); the device, the link and its target, the FIFO stay",
        check_not_regular,
    ),
    Check(
        "race-in-process",
        "Another run writes the CSV after this run's checks passed",
        "this run refuses as soon as its CSV is written (`… exists; pass --force to replace it`, "
        "status 2), prints no result and writes no PNG; the other run's file is untouched",
        check_race_in_process,
    ),
    Check(
        "race-two-processes",
        "Two real runs write the same outputs at the same time (seeds 1 and 2)",
        "one wins with both files whole (its CSV equals a run of its seed alone), the other "
        "exits 2 with `… exists; pass --force to replace it`",
        check_race_processes,
    ),
    Line(
        "refused-run-creates-no-folder-optimize",
        "a refused run (target out of reach) with `--out` a new folder",
        ("optimize", P3, "--effort", "0.05", "--target", "5,5,5", "--out", "{out}/new/deeper"),
        ("no pose", "target"),
    ),
    Line(
        "refused-run-creates-no-folder-compare",
        "a refused run (unknown pose) with `--out` a new folder",
        ("compare", P3, "--pose", "bogus", "--out", "{out}/new"),
        ("no pose 'bogus'",),
    ),
    Line(
        "refused-run-creates-no-folder-trajectory",
        "a refused run (bad trajectory) with `--out` a new folder",
        ("audit", P3, "--trajectory", "{t_nan}", "--out", "{out}/new"),
        ("nan",),
    ),
    Line(
        "output-is-a-folder",
        "`--samples --out`: the CSV's name is taken by a folder",
        ("audit", P3, "--samples", "4", "--out", "{out}"),
        ("planar_3r_workspace.csv is a folder",),
        existing=("planar_3r_workspace.csv/",),
    ),
]


# --------------------------------------------------------------------------------------------
# 8. Shared state
# --------------------------------------------------------------------------------------------


def _refused(change: Callable[[], object], error: type[BaseException]) -> None:
    try:
        change()
    except error:
        return
    raise AssertionError("a change to shared state was accepted")


def check_arrays_read_only(fx: Fixtures, work: Path) -> None:
    kin = ftarm.load_arm(P3).kin
    lower, upper = kin.lower.copy(), kin.upper.copy()
    for name in ("lower", "upper", "prismatic", "continuous", "full_q"):
        array = getattr(kin, name)

        def change(a: np.ndarray = array) -> None:
            a[0] = a[0] + 1

        _refused(change, ValueError)
    fresh = ftarm.load_arm(P3).kin
    assert np.array_equal(fresh.lower, lower) and np.array_equal(fresh.upper, upper)


def check_mappings_read_only(fx: Fixtures, work: Path) -> None:
    from ftarm.arm.registry import get_spec, registry

    arm = ftarm.load_arm("panda")
    kin = arm.kin
    ready = arm.pose("ready")

    def locked() -> None:
        kin.locked["panda_finger_joint1"] = 0.5  # type: ignore[index]

    def spec_pose() -> None:
        get_spec("panda").poses["ready"] = (0.0,) * 7  # type: ignore[index]

    def entry() -> None:
        registry()["bogus"] = get_spec("panda")  # type: ignore[index]

    def cell() -> None:
        get_spec("panda").cell["obstacle"] = []  # type: ignore[index]

    for change in (locked, spec_pose, entry, cell):
        _refused(change, TypeError)
    assert np.array_equal(ftarm.load_arm("panda").pose("ready"), ready)


def check_pinocchio_models_private(fx: Fixtures, work: Path) -> None:
    first = ftarm.load_arm(P3)
    lower = first.kin.model.lowerPositionLimit.copy()
    J = first.jacobian([0.0, 0.0, 0.0])
    first.kin.model.lowerPositionLimit[0] = 1.0  # Pinocchio's arrays cannot be read-only
    first.kin.model.jointPlacements[2].translation[0] = 5.0
    first.kin.full_model.upperPositionLimit[0] = -1.0
    assert not np.allclose(first.jacobian([0.0, 0.0, 0.0]), J)  # the change took, there
    again = ftarm.load_arm(P3)
    assert np.array_equal(again.kin.model.lowerPositionLimit, lower)
    assert again.kin.full_model.upperPositionLimit[0] > 0
    assert np.array_equal(again.jacobian([0.0, 0.0, 0.0]), J)


SHARED_STATE: list[Case] = [
    Check(
        "arrays-read-only",
        "`load_arm('planar_3r').kin.lower[0] = 1.0` (and `upper`, `prismatic`, `continuous`, "
        "`full_q`)",
        "`ValueError: assignment destination is read-only`; the next `load_arm` sees the "
        "limits of the file",
        check_arrays_read_only,
    ),
    Check(
        "mappings-read-only",
        "Assigning into `kin.locked`, `get_spec(...).poses`, `get_spec(...).cell` or `registry()`",
        "`TypeError` (mapping proxies); the registry's poses stay as in its files",
        check_mappings_read_only,
    ),
    Check(
        "pinocchio-models-private",
        "Changing `arm.kin.model` or `arm.kin.full_model` (Pinocchio's arrays are writeable)",
        "changes that arm only: each `load_arm` gets its own copy of the cached Pinocchio models",
        check_pinocchio_models_private,
    ),
]


# --------------------------------------------------------------------------------------------
# 9. Tests that cannot fail
# --------------------------------------------------------------------------------------------


def _erratum(equation: str) -> dict:
    from ftarm import paper

    return next(e for e in paper.errata() if e["equation"] == equation)


def check_eq14_computed(fx: Fixtures, work: Path) -> None:
    from ftarm import paper

    assert _erratum("14")["holds"] is True
    corrected = paper.eq14_rotations
    with mock.patch.object(paper, "eq14_rotations", lambda n, printed=False: corrected(n)):
        assert _erratum("14")["holds"] is False  # the printed reading made right: no erratum


def check_section2_computed(fx: Fixtures, work: Path) -> None:
    from ftarm import paper
    from ftarm.designs.givens import haar_orthogonal

    assert _erratum("text of Section II")["holds"] is True
    skewed = haar_orthogonal(3, np.random.default_rng(1))  # orthogonal, not optimal
    with mock.patch.object(paper, "eq16_vt", lambda: skewed):
        assert _erratum("text of Section II")["holds"] is False


def check_paper_ok(fx: Fixtures, work: Path) -> None:
    import json

    from ftarm import paper
    from ftarm.designs.givens import haar_orthogonal

    status, out, err = call_main(["paper", "--json", "--max-n", "3"])
    assert status == 0 and json.loads(out)["ok"] is True, err
    skewed = haar_orthogonal(3, np.random.default_rng(1))
    with mock.patch.object(paper, "eq16_vt", lambda: skewed):
        status, out, err = call_main(["paper", "--json", "--max-n", "3"])
    assert status == 1 and json.loads(out)["ok"] is False


def check_robot_commands_covered(fx: Fixtures, work: Path) -> None:
    from ftarm.cli import cli

    takes_robot = {
        name for name, cmd in cli.commands.items() if any(p.name == "robot" for p in cmd.params)
    }
    # map, reach, plan and limits check their ROBOT through the same load_robot;
    # their own inputs are rows of the cell-map-reach section, not yet of the robot matrix
    assert takes_robot == set(ROBOT_COMMANDS) | set(NOT_IN_MATRIX), takes_robot
    for case in ROBOT_INPUTS:
        assert isinstance(case, Bad)
        assert "show" in case.commands or set(case.commands) <= set(FAILURE_COMMANDS), case.id


# The peak RSS of this process image: VmHWM of /proc/self/status. (ru_maxrss would not do: on
# Linux it carries the parent's peak across fork and exec, so a big test runner hides it.)
_RSS_CODE = """
import sys
import ftarm
from ftarm.audit.audit import audit_workspace

def peak():
    with open("/proc/self/status") as status:
        line = next(x for x in status if x.startswith("VmHWM:"))
    return int(line.split()[1]) * 1024  # kB

arm = ftarm.load_arm("panda")
samples = int(sys.argv[1])
audit_workspace(arm, 20_000, chunk=4096)  # compile and warm up
base = peak()
audit_workspace(arm, samples, chunk=4096)
chunked = peak() - base
audit_workspace(arm, samples, chunk=samples)
print(chunked, peak() - base - chunked)
"""

#: Poses of the memory check, and what each may keep (worst case, index, critical joint).
RSS_SAMPLES = 200_000
RSS_PER_POSE = 24


def check_memory_bounded(fx: Fixtures, work: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-c", _RSS_CODE, str(RSS_SAMPLES)],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    chunked, unchunked = (int(v) for v in proc.stdout.split())
    bound = RSS_PER_POSE * RSS_SAMPLES + 32 * 2**20
    assert chunked < bound, f"peak RSS grew by {chunked / 2**20:.0f} MiB in chunks of 4096"
    # The measurement sees memory: one chunk of all the poses needs far more.
    assert unchunked > 2 * bound, f"one big chunk only grew RSS by {unchunked / 2**20:.0f} MiB"


TESTS_THAT_CAN_FAIL: list[Case] = [
    Check(
        "errata-eq14-computed",
        "`ftarm paper`: the erratum of eq. (14)",
        "is recomputed (`holds` is not written down): the printed product leaves the column "
        "norms unequal; made right by a patch, `holds` turns false",
        check_eq14_computed,
    ),
    Check(
        "errata-section2-computed",
        "`ftarm paper`: the erratum of Section II's text",
        "is recomputed from eq. (16): with a skewed V^T patched in, `holds` turns false",
        check_section2_computed,
    ),
    Check(
        "paper-ok-required",
        "`ftarm paper --json` and its `ok` key",
        "the key is required (not `.get('ok', True)`); a broken example makes it false and "
        "the exit status 1",
        check_paper_ok,
    ),
    Check(
        "robot-commands-covered",
        "Every command that takes ROBOT",
        "is in the robot-input matrix (no conditional makes `show` vanish); every robot input "
        "runs with `show`",
        check_robot_commands_covered,
    ),
    Check(
        "memory-bounded",
        f"A workspace audit of {RSS_SAMPLES:,} Panda poses in chunks of 4096 (a real process)",
        f"its peak RSS grows by less than {RSS_PER_POSE} bytes per pose + 32 MiB; the same "
        "audit in one chunk grows it by more than twice that (so the measurement sees memory)",
        check_memory_bounded,
    ),
]


HEAD = """\
# Reliability: what ftarm does with bad input, signals, races and numerical edges

<!-- Generated by `python scripts/docs/reliability_page.py` from tests/reliability_cases.py, with
the messages of real runs; tests/test_reliability.py fails when this page is stale. -->

ftarm refuses bad input early, with one line that says what is wrong and how to get out of it,
and it never leaves a half-written or unwanted file behind. This page states the rules, then
lists, class by class, every case the test suite tries, with what ftarm says and the test that
checks it (`tests/test_reliability.py`). It is generated from the table of cases
(`tests/reliability_cases.py`): `python scripts/docs/reliability_page.py` runs every case and
rewrites it, and a test fails when it is stale.

## The rules

* **One exception hierarchy.** Every error the library raises on purpose derives from
  `ftarm.FtarmError` (`ftarm/exceptions.py`): `InvalidInputError` (also a `ValueError`) and its
  subclasses `ModelError`, `FrameNotFoundError`, `JointNotFoundError`, `RobotNotFoundError`,
  `TooManySubsetsError`, `NotOrthogonalError`; `OutputError`; `ConvergenceError`. Messages are
  one line; they name the problem and the way out, and list the valid choices where there are
  some (robot names, close frame names, joint names, task names, pose names).
* **One line on stderr.** The command line prints `ftarm: error: MESSAGE` on a single line to
  stderr and nothing on stdout (so a `--json` consumer never gets half an object).
* **Exit status.** `2` for usage and input errors (bad options, bad files, bad values, outputs
  that exist or cannot be written); `1` for anything else: a method that did not converge
  (`ConvergenceError`) or an unexpected bug, which prints
  `ftarm: error: internal error (TYPE: text); rerun with --debug and report it`; `130` after
  Ctrl-C (`ftarm: error: interrupted`) and `128 + N` after SIGTERM or SIGHUP
  (`ftarm: error: stopped by SIGTERM`).
* **`--debug`** (anywhere on the line) shows the full traceback instead.
* **Outputs.** A file that exists is never replaced without `--force`; outputs are checked
  (existence, writable folder) *before* any work is done, so a refused run writes nothing.
* **Atomic writes.** Every file ftarm writes (locked URDF, result JSON, workspace CSV, PNG
  figures, HTML page, `atlas.md`/`atlas.json`) is written to a temporary file in the destination
  folder, flushed with `fsync`, then published under its name (`ftarm/io/files.py`): a new file by
  a hard link, which never replaces a file another run wrote meanwhile; with `--force` by a
  rename over a regular file (never over a device, a link or a folder). The files of a run are
  one outcome: a failed, interrupted or stopped run leaves the old files or none, never half of
  one, and no folder it created.

## Unusual URDFs: how they are treated

* **DOCTYPE and entities are refused outright.** URDF never needs a document type declaration,
  so any file containing `<!DOCTYPE` or `<!ENTITY` is refused before any XML parser sees it
  (`ftarm/description/urdf.py`). A file with `<!ENTITY x SYSTEM "file:///...">` therefore cannot
  leak the
  referenced file into anything ftarm prints or writes. The same file saved as UTF-16 (where the
  bytes of `<!DOCTYPE` are not ASCII) is refused by the XML check (`undefined entity`); the tests
  check that the secret's content appears neither on stdout, on stderr nor in any file.
* **Mimic joints** are never arm joints: they are locked with the other non-arm joints (the
  default joint list leaves them out; naming one in `--joints` is an error).
* **Floating and planar joints** are locked at their neutral placement: the base is fixed to the
  world. A URDF whose arm hangs below a `floating` joint loads with the joints after it; naming
  the floating joint in `--joints` is an error.
* **Branched robots** need `--tip`; the message lists the frames at the branch ends.
* **q outside the joint limits** is an error whose message names the joint, its value and
  limits, and the flag `--allow-outside-limits`, which accepts it (audit, compare, show, lock
  `--at`, trajectories).
* **Unreadable files.** The test makes the file `chmod 000`; when the tests run as root (who
  reads it anyway) the `EACCES` a normal user gets is simulated, so the message shown is the one
  a normal user sees.

## The table

Messages were copied from real runs (`ftarm.cli.main`, the same function the `ftarm`
executable runs, or a real `python -m ftarm` process); each is printed after `ftarm: error: `
on one line. `<tmp>` is the folder of the fixtures (small planar 3-joint URDFs and CSVs
written by the test), `<work>` the case's working folder and `<out>` an empty output folder in
it. Messages longer than the column are cut at `…`. Every refused in-process run is checked
for one line on stderr starting with `ftarm: error:`, the exit status shown, no traceback, an
empty stdout, words naming the problem (and the way out), and no new, changed or removed file
or folder.
"""


# --------------------------------------------------------------------------------------------
# Cells, maps, reach, plan and synthesize (the rows main's branches kept by hand)
# --------------------------------------------------------------------------------------------


@fixture_writer
def _cell_map_reach_files(d: Path) -> dict[str, Path]:
    fx: dict[str, Path] = {}
    _put(d, fx, "c_badkey.toml", '[[obstacle]]\ntype = "box"\nsize = [1, 1, 1]\ncolor = "red"\n')
    _put(d, fx, "c_ball.toml", '[[obstacle]]\ntype = "sphere"\nradius = 3.0\n')
    _put(
        d,
        fx,
        "c_bad.srdf",
        '<robot name="p"><disable_collisions link1="nope" link2="panda_link1"/></robot>',
    )
    fx["c_missing"] = d / "c_missing.toml"
    _put(d, fx, "r_nan.csv", "x,y,z\n0.4,nan,0.4\n")
    _put(d, fx, "r_xy.csv", "x,y\n0.4,0.0\n")
    _put(d, fx, "r_good.csv", "x,y,z\n0.4,0.0,0.4\n")
    _put(d, fx, "p_q.csv", "x,y,q\n0.1,0.2,1\n0.1,0.3,1\n")
    _put(d, fx, "p_back.csv", "time,x,y\n0,0.1,0.2\n0,0.1,0.3\n")
    _put(d, fx, "p_one.csv", "x,y\n0.1,0.2\n")
    _put(
        d,
        fx,
        "c_far.toml",
        '[[obstacle]]\ntype = "sphere"\nradius = 0.1\nposition = [1e200, 0, 0]\n',
    )
    _put(d, fx, "c_huge.toml", '[[obstacle]]\ntype = "sphere"\nradius = 1e300\n')
    _put(d, fx, "r_three.csv", "x,y,z\n0.4,0.0,0.4\n0.4,0.1,0.4\n0.4,0.2,0.4\n")
    _put(d, fx, "l_three.csv", "x,y\n0.4,0.0\n0.4,0.1\n0.4,0.2\n")
    sparse = d / "c_sparse.srdf"
    with sparse.open("wb") as handle:
        handle.truncate(3 * 2**30)  # 3 GiB of nothing: no disk used
    fx["c_sparse"] = sparse
    return fx


OPT_PANDA = ("optimize", "panda", "--effort", "0.02")
MAP_PANDA = ("map", "panda", "--task", "position", "--no-collisions")
REACH_PANDA = ("reach", "panda", "--targets", "{r_good}")
PLAN_P3 = ("plan", P3, "--start", "0.3,0.5,0.5")

CELL_INPUTS: list[Case] = [
    Line(
        "cell-clearance-negative",
        "optimize --clearance -0.01",
        (*OPT_PANDA, "--clearance", "-0.01", "--out", "{out}"),
        ("--clearance", ">= 0"),
    ),
    Line(
        "cell-limit-margin-too-large",
        "optimize --limit-margin 2 (over half of panda_joint2's range)",
        (*OPT_PANDA, "--limit-margin", "2", "--out", "{out}"),
        ("leaves no room for panda_joint2",),
    ),
    Line(
        "cell-limit-margin-negative",
        "optimize --limit-margin -1",
        (*OPT_PANDA, "--limit-margin", "-1", "--out", "{out}"),
        ("--limit-margin",),
    ),
    Line(
        "cell-unknown-key",
        "--cell with an unknown key",
        (*OPT_PANDA, "--cell", "{c_badkey}", "--out", "{out}"),
        ("unknown key 'color'",),
    ),
    Line(
        "cell-missing",
        "--cell that does not exist",
        (*OPT_PANDA, "--cell", "{c_missing}", "--out", "{out}"),
        (
            "cell file",
            "does not exist",
        ),
    ),
    Line(
        "cell-device",
        "--cell /dev/zero (a device: endless)",
        (*OPT_PANDA, "--cell", "/dev/zero", "--out", "{out}"),
        ("/dev/zero is a device",),
    ),
    Line(
        "cell-srdf-device",
        "--srdf /dev/zero",
        (*OPT_PANDA, "--srdf", "/dev/zero", "--out", "{out}"),
        ("/dev/zero is a device",),
    ),
    Line(
        "cell-srdf-sparse",
        "a sparse 3 GiB --srdf (refused before a byte is read)",
        (*OPT_PANDA, "--srdf", "{c_sparse}", "--out", "{out}"),
        ("3.0 GiB", "over the"),
    ),
    Line(
        "cell-srdf-unknown-link",
        "--srdf naming a link the URDF lacks",
        (*OPT_PANDA, "--srdf", "{c_bad}", "--out", "{out}"),
        ("names link 'nope'",),
    ),
    Line(
        "cell-and-no-cell",
        "--cell FILE --no-cell",
        (*OPT_PANDA, "--cell", "{c_badkey}", "--no-cell", "--out", "{out}"),
        ("not both",),
    ),
    Line(
        "cell-no-clear-pose",
        "a cell in which no pose is clear (a 3 m ball around the base)",
        (*OPT_PANDA, "--cell", "{c_ball}", "--out", "{out}"),
        ("no sampled pose of panda",),
    ),
    Line(
        "cell-no-clear-pose-audit",
        "audit --samples 64 --collision-free in that cell",
        ("audit", "panda", "--samples", "64", "--collision-free", "--cell", "{c_ball}"),
        ("no sampled pose of panda",),
    ),
]

MAP_INPUTS: list[Case] = [
    Line(
        "map-region-x-empty",
        "map --region with x0 >= x1",
        (*MAP_PANDA, "--region", "0.6:0.3,-0.1:0.1,0.2:0.5", "--out", "{out}"),
        ("x range 0.6:0.3 is empty",),
    ),
    Line(
        "map-region-y-empty",
        "map --region with y0 >= y1",
        (*MAP_PANDA, "--region", "0.3:0.6,0.1:-0.1,0.2:0.5", "--out", "{out}"),
        ("y range",),
    ),
    Line(
        "map-region-malformed",
        "map --region 0.3:0.6,0.1",
        (*MAP_PANDA, "--region", "0.3:0.6,0.1", "--out", "{out}"),
        ("--region must be x0:x1,y0:y1,z0:z1",),
    ),
    Line(
        "map-region-one-range",
        "map --region 0.3:0.6",
        (*MAP_PANDA, "--region", "0.3:0.6", "--out", "{out}"),
        ("x0:x1,y0:y1,z0:z1",),
    ),
    Line(
        "map-cell-size-zero",
        "map --cube-size 0",
        (*MAP_PANDA, "--cube-size", "0", "--out", "{out}"),
        ("cell size must be a positive",),
    ),
    Line(
        "map-too-many-cells",
        "map --region -1:1,-1:1,0:1 --cube-size 0.005 (16 million cells)",
        (*MAP_PANDA, "--region", "-1:1,-1:1,0:1", "--cube-size", "0.005", "--out", "{out}"),
        ("over the cap of 250000", "--max-cells"),
    ),
    Line(
        "map-cell-size-tiny",
        "map --cube-size 1e-300 (counts past 2^63 would wrap in an int64 cast)",
        ("map", P3, "--cube-size", "1e-300", "--no-collisions", "--out", "{out}"),
        ("more than 2^62 cells", "over the cap of 250000", "--max-cells"),
    ),
    Line(
        "map-region-2e32",
        "map of 2^32 x 2^32 cubes (a product that wraps in int64)",
        (
            "map",
            P3,
            "--region",
            "0:4294967296,0:4294967296,0:1",
            "--cube-size",
            "1",
            "--no-collisions",
            "--out",
            "{out}",
        ),
        ("18446744073709551616 cells", "over the cap of 250000", "--max-cells"),
    ),
    Line(
        "reach-cell-size-tiny",
        "reach --region with --cube-size 1e-300 (once a silently empty answer)",
        ("reach", P3, "--region", "-1:1,-1:1", "--cube-size", "1e-300", "--out", "{out}"),
        ("more than 2^62 cells", "over the cap of 20000", "--max-cells"),
    ),
    Line(
        "reach-region-2e32",
        "reach --region of 2^32 x 2^32 squares, --max-cells raised to 2^62",
        (
            "reach",
            P3,
            "--region",
            "0:4294967296,0:4294967296",
            "--cube-size",
            "1",
            "--max-cells",
            "4611686018427387904",
            "--out",
            "{out}",
        ),
        ("18446744073709551616 cells", "over the cap of 4611686018427387904"),
    ),
    Line(
        "map-samples-over-cap",
        "map --samples 1000000000",
        (*MAP_PANDA, "--samples", "1000000000", "--out", "{out}"),
        ("--samples 1000000000 is over the cap", "raise --max-samples"),
    ),
    Line(
        "map-samples-cap-raised",
        "map --samples 20000000 --max-samples 20000000 (the cap raised: the run gets past it, "
        "to the existing output)",
        (*MAP_PANDA, "--samples", "20000000", "--max-samples", "20000000", "--out", "{out}"),
        ("panda_map.csv exists", "--force"),
        existing=("panda_map.csv",),
    ),
    Line(
        "map-orientation-malformed",
        "map --orientation 1,2",
        (*MAP_PANDA, "--orientation", "1,2", "--out", "{out}"),
        ("three numbers roll,pitch,yaw",),
    ),
    Line(
        "map-out-of-reach",
        "map --region 3:3.1,3:3.1,3:3.1 (out of reach: the map is empty, nothing written)",
        (*MAP_PANDA, "--region", "3:3.1,3:3.1,3:3.1", "--samples", "4096", "--out", "{out}"),
        ("the map is empty",),
        progress=(
            "panda: sampling poses",
            "panda: climbing in every cell",
            "panda: polishing cells",
        ),
    ),
]

REACH_PLAN_INPUTS: list[Case] = [
    Line(
        "targets-bom",
        "reach --targets of a CSV that starts with a UTF-8 BOM (its error is about its data, "
        "not a column named '\\ufeffx')",
        ("reach", P3, "--targets", "{t_bom}", "--no-collisions", "--out", "{out}"),
        ("line 3, column 'y'", "'nope' is not a number"),
    ),
    Line(
        "path-bom",
        "plan --path of a CSV that starts with a UTF-8 BOM",
        (*PLAN_P3, "--path", "{p_bom}", "--no-collisions", "--out", "{out}"),
        ("line 3, column 'y'", "'nope' is not a number"),
    ),
    Line(
        "cell-bom",
        "--cell of a TOML file that starts with a UTF-8 BOM (once 'not valid TOML' at line 1)",
        ("audit", "panda", "--cell", "{c_bom}"),
        ("radius",),
    ),
    Line(
        "targets-underscore",
        "reach --targets with `1_5` in a cell (Python's float() reads 15)",
        ("reach", P3, "--targets", "{t_underscore}", "--no-collisions", "--out", "{out}"),
        ("'1_5' is not a number",),
    ),
    Line(
        "targets-indic-digit",
        "reach --targets with an Arabic-Indic 1 in a cell (Python's float() reads 1)",
        ("reach", P3, "--targets", "{t_indic}", "--no-collisions", "--out", "{out}"),
        ("'\u0661' is not a number",),
    ),
    Line(
        "path-underscore",
        "plan --path with `1_0` in its time column",
        (*PLAN_P3, "--path", "{p_underscore}", "--no-collisions", "--out", "{out}"),
        ("'1_0' is not a number",),
    ),
    Line(
        "trajectory-underscore",
        "audit --trajectory with `1_5` in a joint column",
        ("audit", P3, "--trajectory", "{tr_underscore}"),
        ("'1_5' is not a number",),
    ),
    Line(
        "reach-targets-device",
        "reach --targets /dev/zero",
        ("reach", "panda", "--targets", "/dev/zero", "--out", "{out}"),
        ("/dev/zero is a device",),
    ),
    Line(
        "reach-targets-over-cap",
        "a targets file of more rows than --max-cells (3 rows, --max-cells 2)",
        (*REACH_PANDA[:2], "--targets", "{r_three}", "--max-cells", "2", "--out", "{out}"),
        ("3 targets, over the cap of 2", "raise --max-cells"),
    ),
    Line(
        "reach-angles-over-cap",
        "reach --angles 1000000",
        (*REACH_PANDA, "--angles", "1000000", "--out", "{out}"),
        ("--angles 1000000 is over the cap", "raise --max-angles"),
    ),
    Line(
        "reach-bisections-over-cap",
        "reach --bisections 1000000",
        (*REACH_PANDA, "--bisections", "1000000", "--out", "{out}"),
        ("--bisections 1000000 is over the cap", "raise --max-bisections"),
    ),
    Line(
        "reach-starts-over-cap",
        "reach --starts 100000000",
        (*REACH_PANDA, "--starts", "100000000", "--out", "{out}"),
        ("--starts 100000000 is over the cap", "raise --max-starts"),
    ),
    Line(
        "reach-angles-cap-raised",
        "reach --angles 2000 --max-angles 2000 (the cap raised: the run gets past it, to the "
        "existing output)",
        (*REACH_PANDA, "--angles", "2000", "--max-angles", "2000", "--out", "{out}"),
        ("panda_reach.csv exists", "--force"),
        existing=("panda_reach.csv",),
    ),
    Line(
        "limits-targets-over-cap",
        "limits: a targets file of more rows than --max-cells (3 rows, --max-cells 2)",
        ("limits", P3, "--targets", "{l_three}", "--max-cells", "2"),
        ("3 targets, over the cap of 2", "raise --max-cells"),
    ),
    Line(
        "limits-planar-clearance",
        "limits on a planar 3R with --clearance (its exact design has no collision model)",
        ("limits", P3, "--region", "-1:1,-1:1", "--cube-size", "0.2", "--clearance", "0.02"),
        ("--clearance", "no collision model"),
    ),
    Line(
        "limits-spatial-fix-outside",
        "limits on a spatial arm: a --fix range outside the joint's limits",
        (
            "limits",
            "panda",
            "--region",
            "0.4:0.5,-0.05:0.05,0.3:0.4",
            "--fix",
            "panda_joint4=-4:0",
            "--out",
            "{out}",
        ),
        ("leaves the joint's limits", "within its limits"),
    ),
    Line(
        "limits-spatial-empty-region",
        "limits on a spatial arm: a region out of the arm's reach",
        ("limits", "panda", "--region", "5:6,5:6,5:6", "--out", "{out}"),
        ("no target within", "give a region that meets it"),
    ),
    Line(
        "limits-spatial-cube-size-zero",
        "limits on a spatial arm: --cube-size 0 (the message names the flag)",
        (
            "limits",
            "panda",
            "--region",
            "0.4:0.5,-0.05:0.05,0.3:0.4",
            "--cube-size",
            "0",
            "--out",
            "{out}",
        ),
        ("positive number of metres", "--cube-size"),
    ),
    Line(
        "limits-lock-range",
        "limits --lock-range (reach's option: limits designs the lock ranges)",
        (
            "limits",
            "panda",
            "--region",
            "0.4:0.5,-0.05:0.05,0.3:0.4",
            "--lock-range",
            "panda_joint4=-2:-1",
            "--out",
            "{out}",
        ),
        ("--fix JOINT=LO:HI", "--start JOINT=LO:HI"),
    ),
    Line(
        "limits-spatial-region-pose-task",
        "limits --task pose with a --region (cube centres have no orientation; limits has no "
        "--orientation)",
        (
            "limits",
            "panda",
            "--task",
            "pose",
            "--region",
            "0.4:0.5,-0.05:0.05,0.3:0.4",
            "--out",
            "{out}",
        ),
        ("--task position", "roll,pitch,yaw"),
    ),
    Line(
        "limits-spatial-probability",
        "limits on a spatial arm: a failure probability outside [0, 1]",
        (
            "limits",
            "panda",
            "--region",
            "0.4:0.5,-0.05:0.05,0.3:0.4",
            "--failure-probability",
            "panda_joint2=1.5",
            "--out",
            "{out}",
        ),
        ("panda_joint2", "[0, 1]"),
    ),
    Line(
        "limits-spatial-probability-sum",
        "limits --objective probability on a spatial arm: failure probabilities summing past 1",
        (
            "limits",
            "panda",
            "--region",
            "0.4:0.5,-0.05:0.05,0.3:0.4",
            "--objective",
            "probability",
            "--failure-probability",
            "panda_joint2=0.6",
            "--failure-probability",
            "panda_joint4=0.6",
            "--out",
            "{out}",
        ),
        ("sum to 1.2 > 1", "smaller probabilities"),
    ),
    Line(
        "reach-targets-cap-raised",
        "a targets file of 3 rows with --max-cells 3 (the cap raised: past it, to the existing "
        "output)",
        (*REACH_PANDA[:2], "--targets", "{r_three}", "--max-cells", "3", "--out", "{out}"),
        ("panda_reach.csv exists", "--force"),
        existing=("panda_reach.csv",),
    ),
    Line(
        "plan-size-inf",
        "plan --path circle --size inf (refused before any NumPy warning)",
        (*PLAN_P3, "--path", "circle", "--size", "inf"),
        ("--size", "positive number of metres"),
    ),
    Line(
        "plan-direction-zero",
        "plan --path line --direction 0,0,0 (refused before the start pose is searched)",
        (*PLAN_P3, "--path", "line", "--direction", "0,0,0", "--out", "{out}"),
        ("direction must not be zero",),
    ),
    Line(
        "plan-direction-nan",
        "plan --path line --direction nan,0,0 (blames the direction, no NumPy repr)",
        (*PLAN_P3, "--path", "line", "--direction", "nan,0,0"),
        ("--direction", "three numbers x,y,z, all finite", "'nan,0,0'"),
    ),
    Line(
        "plan-direction-inf",
        "plan --path line --direction 1,inf,0",
        (*PLAN_P3, "--path", "line", "--direction", "1,inf,0"),
        ("--direction", "all finite"),
    ),
    Line(
        "plan-centre-nan",
        "plan --path circle --centre 0.3,nan,0",
        (*PLAN_P3, "--path", "circle", "--centre", "0.3,nan,0"),
        ("--centre", "all finite"),
    ),
    Line(
        "optimize-target-huge",
        "optimize --target 1e308,0,0 (one line, no overflow warnings)",
        ("optimize", P3, "--effort", "0.05", "--target", "1e308,0,0"),
        ("over 1e6 m", "out of any arm's reach"),
    ),
    Line(
        "cell-sphere-far",
        "a cell sphere at 1e200 m (its distances would overflow)",
        ("optimize", "panda", "--effort", "0.02", "--cell", "{c_far}", "--out", "{out}"),
        ("position must be within 1e+06",),
    ),
    Line(
        "cell-sphere-huge",
        "a cell sphere of radius 1e300 m",
        ("optimize", "panda", "--effort", "0.02", "--cell", "{c_huge}", "--out", "{out}"),
        ("radius must be a positive number [m] of at most 1e+06",),
    ),
    Line(
        "plan-waypoints-over-cap",
        "plan --waypoints 1000000000",
        (*PLAN_P3, "--path", "circle", "--size", "0.2", "--waypoints", "1000000000"),
        ("--waypoints 1000000000 is over the cap", "raise --max-waypoints"),
    ),
    Line(
        "plan-failure-times-over-cap",
        "plan --failure-times 1000000000",
        (*PLAN_P3, "--path", "circle", "--size", "0.2", "--failure-times", "1000000000"),
        ("--failure-times 1000000000 is over the cap", "raise --max-failure-times"),
    ),
    Line(
        "plan-waypoints-cap-raised",
        "plan --waypoints 200000 --max-waypoints 200000 (the cap raised: past it, to the "
        "existing output)",
        (
            *PLAN_P3,
            "--path",
            "circle",
            "--size",
            "0.2",
            "--waypoints",
            "200000",
            "--max-waypoints",
            "200000",
            "--out",
            "{out}",
        ),
        ("planar_3r_plan.csv exists", "--force"),
        existing=("planar_3r_plan.csv",),
    ),
    Line(
        "plan-failure-times-truncated",
        "plan --failure-times 20 on a path of 10 waypoints (only 9 would be used)",
        (
            *PLAN_P3,
            "--path",
            "circle",
            "--size",
            "0.2",
            "--waypoints",
            "10",
            "--failure-times",
            "20",
        ),
        ("more than the path's 9 intervals", "at most 9"),
    ),
    Line(
        "reach-lock-range-outside",
        "reach --lock-range panda_joint4=-3.5:-1 (outside its limits)",
        (*REACH_PANDA, "--lock-range", "panda_joint4=-3.5:-1", "--out", "{out}"),
        ("leaves the joint's limits",),
    ),
    Line(
        "reach-lock-range-degrees",
        "reach --lock-range panda_joint4=-90:-10 (degrees where radians are meant)",
        (*REACH_PANDA, "--lock-range", "panda_joint4=-90:-10", "--out", "{out}"),
        ("leaves the joint's limits", "is it in degrees", "radians"),
    ),
    Line(
        "reach-lock-range-inverted",
        "reach --lock-range panda_joint4=-1:-2",
        (*REACH_PANDA, "--lock-range", "panda_joint4=-1:-2", "--out", "{out}"),
        ("lowest above its highest",),
    ),
    Line(
        "reach-lock-range-unknown-joint",
        "reach --lock-range panda_joint44=-2:-1",
        (*REACH_PANDA, "--lock-range", "panda_joint44=-2:-1", "--out", "{out}"),
        ("did you mean 'panda_joint4'",),
    ),
    Line(
        "reach-lock-range-malformed",
        "reach --lock-range panda_joint4=-2",
        (*REACH_PANDA, "--lock-range", "panda_joint4=-2", "--out", "{out}"),
        ("JOINT=LO:HI",),
    ),
    Line(
        "reach-angles-zero",
        "reach --angles 0",
        (*REACH_PANDA, "--angles", "0", "--out", "{out}"),
        ("lock angles must be at least 1",),
    ),
    Line(
        "reach-no-targets",
        "reach panda (no targets)",
        ("reach", "panda"),
        ("one of --targets, --map or --region",),
    ),
    Line(
        "reach-targets-nan",
        "a targets file with nan",
        ("reach", "panda", "--task", "position", "--targets", "{r_nan}", "--out", "{out}"),
        ("line 2, column 'y': nan is not a finite number",),
    ),
    Line(
        "reach-targets-xy",
        "a targets file x,y with --task position",
        ("reach", "panda", "--task", "position", "--targets", "{r_xy}", "--out", "{out}"),
        ("task position needs x, y, z",),
    ),
    Line(
        "reach-failure-probability-sum",
        "reach --failure-probability summing past 1 (one failure survivable)",
        (
            *REACH_PANDA,
            "--failure-probability",
            "panda_joint1=0.6",
            "--failure-probability",
            "panda_joint4=0.6",
            "--out",
            "{out}",
        ),
        ("sum to 1.2 > 1", "smaller probabilities"),
    ),
    Line(
        "map-failure-probability-unknown-joint",
        "map --failure-probability for a joint the arm does not have",
        (
            "map",
            "panda",
            "--task",
            "position",
            "--region",
            "0.3:0.4,-0.05:0.05,0.2:0.3",
            "--failure-probability",
            "panda_joint9=0.1",
            "--out",
            "{out}",
        ),
        ("panda_joint9", "not a joint of the arm"),
    ),
    Line(
        "plan-failure-probability-outside",
        "plan --failure-probability outside [0, 1]",
        (*PLAN_P3, "--path", "circle", "--failure-probability", "joint2=1.5", "--out", "{out}"),
        ("must be in [0, 1], got 1.5",),
    ),
    Line(
        "plan-path-unknown-column",
        "plan --path FILE with a column q",
        (*PLAN_P3, "--path", "{p_q}", "--out", "{out}"),
        ("unknown column 'q'",),
    ),
    Line(
        "plan-path-times-not-increasing",
        "a path file whose times do not increase",
        (*PLAN_P3, "--path", "{p_back}", "--out", "{out}"),
        ("times must increase",),
    ),
    Line(
        "plan-path-one-waypoint",
        "a path file of one waypoint",
        (*PLAN_P3, "--path", "{p_one}", "--out", "{out}"),
        ("at least 2 waypoints",),
    ),
    Line(
        "plan-ik-pink-planar-task",
        "plan --ik pink in the planar task (refused before the start pose is searched)",
        ("plan", P3, "--path", "circle", "--ik", "pink", "--out", "{out}"),
        ("--ik pink", "position or pose task", "--task position"),
    ),
    Line(
        "plan-task-part-orientation",
        "plan --task x,y,wz (part of an orientation: refused before the start pose is searched)",
        ("plan", P3, "--task", "x,y,wz", "--path", "circle", "--out", "{out}"),
        ("holds part of the orientation", "all three angular rows"),
    ),
    Line(
        "plan-circle-out-of-reach",
        "plan --path circle --size 2.5 (out of reach)",
        (*PLAN_P3, "--path", "circle", "--size", "2.5", "--out", "{out}"),
        ("cannot follow the path",),
    ),
]

SYNTHESIZE_INPUTS: list[Case] = [
    Line(
        "synthesize-too-few-joints",
        "synthesize --joints not above the task dimension",
        ("synthesize", "--task", "pose", "--joints", "6", "--out", "{out}/arm"),
        ("more than 6 joints", "at least 7"),
    ),
    Line(
        "synthesize-unsupported-task",
        "synthesize --task orientation (not supported)",
        ("synthesize", "--task", "orientation", "--joints", "5", "--out", "{out}/arm"),
        ("planar, planar-pose, position, pose",),
    ),
    Line(
        "synthesize-reach-zero",
        "synthesize --reach 0",
        ("synthesize", "--task", "planar", "--joints", "3", "--reach", "0", "--out", "{out}/a"),
        ("--reach", "positive"),
    ),
    Line(
        "synthesize-folder-exists",
        "synthesize --out an existing folder without --force",
        ("synthesize", "--task", "planar", "--joints", "3", "--out", "{out}"),
        ("exists", "--force"),
    ),
    Line(
        "synthesize-reach-and-length",
        "synthesize --reach with --length in a pose task",
        (
            "synthesize",
            "--task",
            "pose",
            "--joints",
            "8",
            "--reach",
            "1",
            "--length",
            "0.1",
            "--out",
            "{out}/arm",
        ),
        ("not both",),
    ),
]


# --------------------------------------------------------------------------------------------
# 4. Silently wrong numbers
# --------------------------------------------------------------------------------------------

_EQ18 = np.array(
    [[np.sqrt(2 / 3), -np.sqrt(1 / 6), -np.sqrt(1 / 6)], [0, np.sqrt(0.5), -np.sqrt(0.5)]]
)


def check_scale_invariance(fx: Fixtures, work: Path) -> None:
    base = ftarm.fault_tolerance(_EQ18)
    batch = np.random.default_rng(7).normal(size=(64, 6, 7))
    ref = ftarm.fault_tolerance(batch)
    for exponent in range(-150, 151, 10):
        s = 10.0**exponent
        one = ftarm.fault_tolerance(s * _EQ18)
        assert abs(float(one.worst_case) / s - float(base.worst_case)) < 1e-12, exponent
        assert np.all(np.isfinite(one.sigma)), exponent
        many = ftarm.fault_tolerance(s * batch)
        np.testing.assert_allclose(many.worst_case / s, ref.worst_case, rtol=1e-9)
        np.testing.assert_array_equal(many.critical_subset, ref.critical_subset)
    unit = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    index = float(ftarm.fault_tolerance(unit).index)
    for exponent in (-1074, -1060, -1040):  # denormal Jacobians
        tiny = ftarm.fault_tolerance(np.ldexp(unit, exponent))
        assert float(tiny.worst_case) > 0, exponent
        assert abs(float(tiny.index) - index) < 1e-12, exponent


def check_plane_normal_huge(fx: Fixtures, work: Path) -> None:
    """Plane normals of any finite size are normalised exactly, without overflow warnings."""
    import warnings

    from ftarm.cell.obstacles import cell_from_mapping

    cases = {
        (0, 0, 1e200): (0.0, 0.0, 1.0),
        (1e200, 1e200, 0): (np.sqrt(0.5), np.sqrt(0.5), 0.0),
        (-1.7e308, 0, 1.7e308): (-np.sqrt(0.5), 0.0, np.sqrt(0.5)),
        (0, 3e-9, 4e-9): (0.0, 0.6, 0.8),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for normal, unit in cases.items():
            table = {"type": "plane", "normal": list(normal)}
            cell = cell_from_mapping({"obstacle": [table]}, source="t", base_dir=work)
            np.testing.assert_allclose(cell.obstacles[0].normal, unit, rtol=1e-15, atol=1e-300)


def check_line_direction_any_size(fx: Fixtures, work: Path) -> None:
    """A line's direction of any finite size is a unit vector, without overflow warnings."""
    import warnings

    from ftarm.failure.plan import line_path

    arm = ftarm.load_arm("panda", task="position")
    cases = {
        (1e308, 1e308, 0): (np.sqrt(0.5), np.sqrt(0.5), 0.0),
        (-1.7e308, 0, 1.7e308): (-np.sqrt(0.5), 0.0, np.sqrt(0.5)),
        (1e-320, 0, 0): (1.0, 0.0, 0.0),
        (0, 3e-9, 4e-9): (0.0, 0.6, 0.8),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for direction, unit in cases.items():
            path = line_path(arm, (0.4, 0.1, 0.5), 0.2, direction=direction, waypoints=3)
            step = np.diff(np.asarray(path.goals.values), axis=0)[0]
            np.testing.assert_allclose(step / 0.1, unit, atol=1e-15)


def check_synthesize_force_over_broken(fx: Fixtures, work: Path) -> None:
    """synthesize --force over an older, broken arm replaces it and measures the new files."""
    folder = work / "out" / "arm"
    assert (
        call_main(["synthesize", "--task", "planar", "--joints", "3", "--out", str(folder)])[0] == 0
    )
    (folder / "arm.urdf").write_text("<robot name='broken'>", encoding="utf-8")  # unreadable
    argv = ["synthesize", "--task", "planar", "--joints", "4", "--out", str(folder), "--force"]
    status, out, err = call_main([*argv, "--json"])
    assert status == 0, err
    import json

    payload = json.loads(out)
    reloaded = ftarm.load_arm(str(folder / "arm.toml"))
    assert reloaded.n == 4
    J = reloaded.jacobian(reloaded.pose("nominal"))
    expected = float(ftarm.fault_tolerance(J, 1).efficiency)
    assert abs(payload["reloaded_efficiency"] - expected) < 1e-9, (payload, expected)


def check_design_2_5_optimum(fx: Fixtures, work: Path) -> None:
    """``design 2 5 --failures 2`` (and 2 6, 3 7) reaches the exact max-min, not the smoothed
    one: 2 5 is sqrt(2/7) to 1e-9, and no pair is below the reported value."""
    from ftarm.designs.two_failures import two_failure_design
    from ftarm.measures.maxmin import exact_index

    design = two_failure_design(2, 5, starts=4)
    assert abs(design.value - np.sqrt(2 / 7)) < 1e-9, design.value
    for m, n in ((2, 6), (3, 7)):
        d = two_failure_design(m, n, starts=4)
        assert d.value == exact_index(d.jacobian, 2) <= d.bound + 1e-12
        assert np.allclose(d.jacobian @ d.jacobian.T, np.eye(m), atol=1e-12)


NUMERIC: list[Case] = [
    Check(
        "line-direction-any-size",
        "a line's direction of any finite size (`1e308,1e308,0`: its norm overflowed, with a "
        "NumPy warning; `1e-320,0,0`: refused as zero)",
        "is scaled by its largest entry, then normalised: a unit vector, no warning",
        check_line_direction_any_size,
    ),
    Check(
        "design-2-5-optimum",
        "`design 2 5 --failures 2`, whose smoothed search stopped 3e-6 short of sqrt(2/7) "
        "(and `design 2 6`, `3 7`)",
        "polishes every start on the exact max-min (SLSQP on min_s sigma_m(J_s) with "
        "J J^T = I): 2 5 reaches sqrt(2/7) = 0.5345225 to 1e-9",
        check_design_2_5_optimum,
    ),
    Check(
        "plane-normal-huge",
        "A cell plane's `normal` of any finite size (`[0, 0, 1e200]`, `[-1.7e308, 0, 1.7e308]`, "
        "`[0, 3e-9, 4e-9]`)",
        "is normalised exactly (scaled by its largest entry first), with no overflow warning",
        check_plane_normal_huge,
    ),
    Check(
        "synthesize-force-over-broken",
        "`synthesize --force` over an older arm whose `arm.urdf` is broken",
        "replaces the files, and `reloaded_efficiency` is that of the new files (the arm is "
        "loaded back from a private copy of the new files before they are published, not "
        "from the folder's old ones)",
        check_synthesize_force_over_broken,
    ),
    Line(
        "mjcf-include",
        "an MJCF with an `<include>` (Pinocchio's parser would drop the part: n = 3, not 4)",
        ("inspect", "--mjcf", "{mj_include}"),
        ("includes 'part.xml'", "refuses MJCF <include>"),
    ),
    Lib(
        "nearest-complex",
        "ftarm.nearest_ideal_design(np.eye(2, 3) + 1e-3j)",
        lambda fx: ftarm.nearest_ideal_design(np.eye(2, 3) + 1e-3j),
        ftarm.InvalidInputError,
        ("complex", "np.real"),
        what="a complex Jacobian for the nearest ideal design",
    ),
    Check(
        "scale-invariance",
        "`fault_tolerance(s * J)` for s = 1e-150, 1e-140, ..., 1e150 (eq. 18's J and 64 random "
        "6 x 7 Jacobians, compiled kernel), and denormal Jacobians down to 2^-1074",
        "`s` times `fault_tolerance(J)` (rtol 1e-9; the same critical joints); a denormal "
        "Jacobian keeps its worst case and index (each Jacobian is scaled by a power of two "
        "before its SVDs); the hypothesis test `tests/measures/test_locked.py::"
        "test_measures_are_scale_invariant` draws more",
        check_scale_invariance,
    ),
    Lib(
        "jacobian-complex",
        "ftarm.fault_tolerance(np.eye(2, 3) + 1e-3j)",
        lambda fx: ftarm.fault_tolerance(np.eye(2, 3) + 1e-3j),
        ftarm.InvalidInputError,
        ("complex", "np.real"),
        what="a complex Jacobian (NumPy would drop the imaginary parts)",
    ),
    Lib(
        "jacobian-text",
        "ftarm.fault_tolerance(np.array([['1', '0', '0'], ['0', '1', '0']]))",
        lambda fx: ftarm.fault_tolerance(np.array([["1", "0", "0"], ["0", "1", "0"]])),
        ftarm.InvalidInputError,
        ("numeric",),
        what="a Jacobian of strings (NumPy would parse them)",
    ),
    Lib(
        "jacobian-overflow",
        "ftarm.fault_tolerance(np.full((2, 3), 1.5e308))",
        lambda fx: ftarm.fault_tolerance(np.full((2, 3), 1.5e308)),
        ftarm.InvalidInputError,
        ("overflow", "scale it down"),
        what="singular values beyond floating point (never printed as inf)",
    ),
    Line(
        "plan-circle-huge",
        "plan --path circle --size 1e300",
        (*PLAN_P3, "--path", "circle", "--size", "1e300", "--out", "{out}"),
        ("cannot follow the path", "out of any reach"),
    ),
]


SECTIONS: tuple[Section, ...] = (
    Section(
        "robot-inputs",
        "Robot inputs, for every command that takes ROBOT",
        "Each row is run with every command listed, with what that command needs to run at "
        "all: `audit … --json`; `inspect … --json`; "
        "`lock … --joint joint1 --at 0 --out <out>/locked.urdf`; "
        "`optimize … --effort 0.05 --out <out> --json`; `compare … --out <out> --json`; "
        "`show … --lock 1 --html <out>/show.html`. The test id is "
        "`tests/test_reliability.py::test_robot_input_matrix[ID-COMMAND]`; `*` stands for each "
        "command.",
        tuple(ROBOT_INPUTS),
    ),
    Section(
        "command-inputs",
        "Inputs of one command",
        "Rows with an existing file run with that file (content `OLD`) already in `<out>`; the "
        "test checks it is unchanged and that no other file appeared.",
        tuple(COMMAND_INPUTS + LINES_SHOW),
    ),
    Section(
        "library",
        "The library",
        "Called directly from Python; each must raise the class shown (a subclass of "
        "`FtarmError`) with a one-line message; the exit column is the class's exit status.",
        tuple(LIBRARY),
    ),
    Section(
        "first-round",
        "Unusual URDFs, flags, atomic writes and real processes",
        "Behaviours that must hold, and a few runs through a real `python -m ftarm` process, "
        "which must follow the same one-line rules.",
        tuple(FIRST_ROUND_CHECKS),
    ),
    Section(
        "code",
        "0. A robot description that would run code",
        "The `xacro` package evaluates `${...}` and `$(eval ...)` with Python's `eval`, guarded "
        "only by a ban on names that begin with `__`. While ftarm expands a xacro file, both "
        "are evaluated by ftarm's own evaluator (`ftarm/description/xacro_expressions.py`), "
        "which walks "
        "the expression and allows literals, properties and arguments, arithmetic, "
        "comparisons, conditionals, indexing, xacro's math and an allow-list of conversions "
        "and string methods; attributes only of xacro's namespaces and of loaded YAML "
        "dictionaries; results of at most a million items. Anything else is refused with one "
        "line naming the construct. The expansion is bounded too: at most 50,000 element "
        "expansions (a macro that calls the previous one twice, level after level) and texts "
        "of at most a million characters (properties that double a string).",
        tuple(CODE),
    ),
    Section(
        "outside",
        "1. Files outside what the user named",
        "The exported page of `ftarm show` embeds every mesh file it draws, and a Collada "
        "mesh's texture images, and people share it. So ftarm resolves every mesh URI itself "
        "(`ftarm/description/meshes.py`): inside the description's folder or a package folder (the "
        "registry's, one given with `--package` or found in a `--package-dir`, on "
        "`ROS_PACKAGE_PATH` or `AMENT_PREFIX_PATH`, or near the description: "
        "`ftarm/description/packages.py`), after following symbolic links, and refuses "
        "with one line any that lands elsewhere, whatever its form (absolute path, `file://`, "
        "`../`, `package://../`, a link, a texture). The same folders bound what a xacro reads: "
        "its `<xacro:include>` files and `xacro.load_yaml` files. Pinocchio then gets only the "
        "paths ftarm checked. Each case here has a file with the secret beside the URDF's "
        "folder; the secret must appear in no output. A cell's `mesh` obstacle follows the same "
        "rule, inside the cell file's folder (or a package folder); a xacro's `$(env)` and "
        "`$(optenv)` values are named where they are copied (a note, and a comment in the "
        "locked URDF).",
        tuple(OUTSIDE),
    ),
    Section(
        "user-errors",
        "2. User errors reported as internal errors",
        "Anything the user supplied that is wrong is an input error: one line, status 2, "
        "never `internal error … report it`.",
        tuple(USER_ERRORS),
    ),
    Section(
        "cell-map-reach",
        "Cells, maps, reach, plan and synthesize",
        "The inputs of the commands that work in a cell (`--cell`, `--srdf`, `--clearance`, "
        "`--limit-margin`), of `map`, `reach`, `plan` and `synthesize`: one line, status 2, "
        "nothing in `--out`. Every check but the empty map, the cell without a clear pose and "
        "the path the healthy arm cannot follow runs before any work; those are found by the "
        "work itself, and nothing is written then either. Input files (`--cell`, `--srdf`, "
        "`--targets`, `--path`) are read with a size cap, and devices are refused; counts have "
        "caps (`--angles`, `--bisections`, `--starts`, `--waypoints`, `--failure-times`, `map "
        "--samples`, a targets file's rows by `--max-cells`, local `--workers`), each raised by "
        "its `--max-...` option, which the refusal names (`--max-angles`, `--max-samples`, "
        "`--max-workers`, ...), and `--failure-times` beyond the path's waypoints is refused, "
        "not truncated.",
        tuple(CELL_INPUTS + MAP_INPUTS + REACH_PLAN_INPUTS + SYNTHESIZE_INPUTS),
    ),
    Section(
        "native",
        "3. Multi-line output from Pinocchio's URDF parser",
        "Pinocchio's URDF parser (urdfdom) writes its complaints straight to file descriptors 1 "
        "and 2, several lines each, and sometimes goes on without the element it could not "
        "read. ftarm checks the URDF itself first (`ftarm/description/urdf.py`) and names the "
        "joint or "
        "link; what only Pinocchio finds is caught at the file-descriptor level "
        "(`ftarm/native.py`, around every parse, robust to exceptions) and told in one line. "
        "These rows run with every command that takes ROBOT; the in-process runs watch the "
        "file descriptors too, and two real processes check stderr whole.",
        tuple(NATIVE),
    ),
    Section(
        "numeric",
        "4. Silently wrong numbers",
        "A result is a finite number or an error: never NaN or inf. The measures scale with "
        "the Jacobian over the whole floating-point range, and what NumPy would convert "
        "silently (complex parts, text) is refused.",
        tuple(NUMERIC),
    ),
    Section(
        "cluster",
        "Running on a cluster",
        "`--workers N` runs a workspace audit on a local Dask cluster, `--scheduler ADDRESS` on "
        "a running one (docs/cli.md). Bad placements are usage errors; a scheduler that does "
        "not answer, or a missing `distributed` extra, is status 1 with one line.",
        tuple(CLUSTER),
    ),
    Section(
        "signals",
        "5. Signals and processes",
        "Ctrl-C (SIGINT) stops a run with status 130 and `ftarm: error: interrupted`; SIGTERM "
        "and SIGHUP with status 128 + N and `ftarm: error: stopped by SIG…`. Either way every "
        "cleanup runs: temporary files and the folders the run created are removed, a live "
        "meshcat server is stopped. A live `ftarm show` stopped by Ctrl-C says `stopped`. "
        "SIGKILL cannot be caught: the destination still never holds half a file (a hidden "
        "`.part` file may stay), and the meshcat server ends by itself, because its stdin is a "
        "pipe from ftarm. Every process here is started from a parent that blocks the stop "
        "signals, as some CI runners do: a signal mask is inherited across exec, so the child "
        "unblocks them (and resets their dispositions) before it becomes ftarm. A signal that "
        "lands inside a compiled (numba) call comes out of it as `SystemError: ... returned a "
        "result with an exception set`; the executor and the command line find the stop behind "
        "it (or the handler's record of it) and report the stop: simulated in the first rows, "
        "and real in `*-map-in-kernels`, a real signal to a map whose time is nearly all "
        "inside numba calls (it failed with a chunk's SystemError in some runs before). The "
        "process keeps its handler "
        "until it exits, so a late SIGTERM cannot kill it after its files are published.",
        tuple(SIGNALS),
    ),
    Section(
        "races",
        "6. Races and clobbering",
        "Outputs are checked before any work. A new file is published by a hard link, which "
        "fails if the name exists (a rename over an exclusively created placeholder where hard "
        "links are missing), so a file another run wrote meanwhile is never replaced; with "
        "`--force` a file is renamed over a regular file, and only at the end of the run. The "
        "files of a run are one outcome: if it fails or is stopped, the files it published are "
        "removed again and nothing is replaced. Folders are only planned until a file is "
        "written into them, so a refused run creates none.",
        tuple(RACES),
    ),
    Section(
        "shared-state",
        "8. Shared state",
        "`load_arm` caches the models it builds, so they are shared by every arm of the same "
        "robot: their arrays are read-only, their mappings are read-only proxies (and so are the "
        "registry's), and each caller gets its own copy of Pinocchio's models, which cannot be "
        "made read-only.",
        tuple(SHARED_STATE),
    ),
    Section(
        "cannot-fail",
        "9. Tests that cannot fail",
        "A test must assert something that could fail. The errata of `ftarm paper` are "
        "recomputed, not written down; JSON keys a test needs are required, not defaulted; no "
        "conditional makes a command's cases vanish; memory is measured, not inferred from "
        "chunk sizes.",
        tuple(TESTS_THAT_CAN_FAIL),
    ),
)


def all_cases() -> list[Case]:
    """Every case of the table, in page order."""
    return [case for section in SECTIONS for case in section.cases]
