"""Reliability: every bad input gets one clear line, the documented exit status, and no output.

For each bad input and each command that accepts it, the command line is run in-process
(``ftarm.cli.main(argv)``) and must:

* return exit status 2 for usage and input errors (1 for anything else, e.g. no convergence);
* print exactly one non-empty line on stderr, starting with ``ftarm: error:``, with no
  traceback, naming the problem (and the way out where there is one: close names,
  ``--force``, ``--allow-outside-limits``, ...);
* print nothing on stdout;
* create or change no file.

A few runs go through a real process to check the same at the process level. The table of
``docs/reliability.md`` lists every input tried here, what ftarm says and the test that checks
it. Bad URDFs are small planar 3-joint robots written into a temporary folder.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import pathlib
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import ftarm
import ftarm.exceptions
from ftarm.cli import cli, main

#: Content of a private file that a URDF with an external entity tries to pull in.
SECRET = "TOPSECRET-c4f1e9-do-not-leak"

HAS_SHOW = "show" in cli.commands

#: Commands that take ROBOT | --urdf and the shared robot options.
ROBOT_COMMANDS = ("audit", "lock", "optimize", "compare", *(("show",) if HAS_SHOW else ()))
#: Commands that take --pose / --q / --allow-outside-limits.
POSE_COMMANDS = ("audit", "compare", *(("show",) if HAS_SHOW else ()))
#: Commands that take --failures for an arm.
FAILURE_COMMANDS = ("audit", "optimize")


# --------------------------------------------------------------------------------------------
# Fixtures: small planar URDFs, good and bad
# --------------------------------------------------------------------------------------------


def _link(name: str) -> str:
    return f'  <link name="{name}"/>\n'


def _joint(name: str, parent: str, child: str, kind: str = "revolute", extra: str = "") -> str:
    xyz = "0 0 0" if parent in ("base", "world") else "0.3 0 0"
    limit = '<limit lower="-2" upper="2" effort="1" velocity="1"/>' if kind == "revolute" else ""
    axis = '<axis xyz="0 0 1"/>' if kind not in ("fixed", "floating") else ""
    return (
        f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/>{axis}{limit}{extra}</joint>\n'
    )


def _robot(body: str, name: str = "arm", head: str = '<?xml version="1.0"?>\n') -> str:
    return f'{head}<robot name="{name}">\n{body}</robot>\n'


def _planar3(base: str = "base") -> str:
    return (
        "".join(_link(n) for n in (base, "l1", "l2", "tip"))
        + _joint("j1", base, "l1")
        + _joint("j2", "l1", "l2")
        + _joint("j3", "l2", "tip")
    )


def write_fixtures(d: Path) -> dict[str, Path]:
    """Write every fixture file into ``d``; return them by name."""
    d.mkdir(parents=True, exist_ok=True)
    fx: dict[str, Path] = {}

    def put(name: str, content: str | bytes) -> None:
        path = d / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
        fx[name.split(".")[0]] = path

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


@pytest.fixture(scope="module")
def fx(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return write_fixtures(tmp_path_factory.mktemp("fixtures"))


def make_unreadable(fx: dict[str, Path], monkeypatch: pytest.MonkeyPatch) -> None:
    """Make fx['unreadable'] unreadable: chmod 000, and as root (who reads anyway) fake EACCES."""
    path = fx["unreadable"]
    path.chmod(0)
    if os.geteuid() == 0:
        original = pathlib.Path.read_bytes

        def read_bytes(self: Path) -> bytes:
            if os.path.abspath(self) == os.path.abspath(path):
                raise PermissionError(errno.EACCES, "Permission denied", str(self))
            return original(self)

        monkeypatch.setattr(pathlib.Path, "read_bytes", read_bytes)


# --------------------------------------------------------------------------------------------
# Running and checking
# --------------------------------------------------------------------------------------------


def run(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str, str]:
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def snapshot(*folders: Path) -> dict[str, str]:
    """Every file under the folders, with a hash of its content."""
    files = {}
    for folder in folders:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                try:
                    data = path.read_bytes()
                except PermissionError:
                    data = b"<unreadable>"
                files[str(path)] = hashlib.sha256(data).hexdigest()
    return files


def all_text(*folders: Path) -> str:
    parts = []
    for folder in folders:
        for path in folder.rglob("*"):
            if path.is_file() and path.name != "secret.txt":
                with contextlib.suppress(PermissionError):
                    parts.append(path.read_bytes().decode("utf-8", "replace"))
    return "\n".join(parts)


def assert_clean_error(
    argv: list[str], status: int, out: str, err: str, expected: int, keywords: tuple[str, ...]
) -> str:
    """The one-line error rules; return the message line. A keyword 'a|b' accepts either."""
    context = f"\n$ ftarm {' '.join(argv)}\nstatus {status}\nstderr {err!r}\nstdout {out[:400]!r}"
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and "Traceback" not in out, context
    assert len(lines) == 1, "stderr must be exactly one line" + context
    line = lines[0]
    assert line.startswith("ftarm: error: "), context
    assert len(line) > len("ftarm: error: ") + 5, context
    assert "internal error" not in line, "an input error must not be an internal error" + context
    assert status == expected, f"exit status {status}, expected {expected}" + context
    assert out == "", "nothing on stdout for a failed run" + context
    low = line.lower()
    for keyword in keywords:
        assert any(k.lower() in low for k in keyword.split("|")), (
            f"message does not mention {keyword!r}" + context
        )
    assert SECRET not in err and SECRET not in out, "the secret leaked" + context
    return line


def expand(args: tuple[str, ...], fx: dict[str, Path], out: Path) -> list[str]:
    names = {k: str(v) for k, v in fx.items()}
    names["out"] = str(out)
    return [a.format_map(names) for a in args]


def command_line(command: str, args: list[str], out: Path) -> list[str]:
    """``command`` with the case's arguments and the options it needs to run at all."""
    joint = "joint1" if args[:1] == ["planar_3r"] else "j1"
    extra = {
        "audit": ["--json"],
        "lock": ["--joint", joint, "--at", "0", "--out", str(out / "locked.urdf")],
        "optimize": ["--effort", "0.05", "--out", str(out), "--json"],
        "compare": ["--out", str(out), "--json"],
        "show": ["--lock", "1", "--html", str(out / "show.html")],
    }[command]
    return [command, *args, *extra]


# --------------------------------------------------------------------------------------------
# The matrix: bad robot inputs x every command that accepts them
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Bad:
    """A bad input for the commands that take ROBOT.

    Attributes:
        id: Test id.
        what: What is wrong, for the table of docs/reliability.md.
        args: ROBOT / --urdf and options; ``{name}`` is a fixture path.
        keywords: Words the message must contain (``a|b``: either).
        commands: The commands that accept the input.
        status: Documented exit status.
        setup: Called with ``(fx, monkeypatch)`` before the run.
    """

    id: str
    what: str
    args: tuple[str, ...]
    keywords: tuple[str, ...]
    commands: tuple[str, ...] = ROBOT_COMMANDS
    status: int = 2
    setup: Callable[[dict[str, Path], pytest.MonkeyPatch], None] | None = None


P3 = "planar_3r"

BAD = [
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

MATRIX = [
    pytest.param(bad, command, id=f"{bad.id}-{command}") for bad in BAD for command in bad.commands
]


@pytest.mark.parametrize(("bad", "command"), MATRIX)
def test_robot_input_matrix(
    bad: Bad,
    command: str,
    fx: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    monkeypatch.chdir(tmp_path)
    if bad.setup is not None:
        bad.setup(fx, monkeypatch)
    argv = command_line(command, expand(bad.args, fx, out), out)
    before = snapshot(tmp_path, fx["good"].parent)
    status, stdout, stderr = run(capsys, argv)
    assert_clean_error(argv, status, stdout, stderr, bad.status, bad.keywords)
    assert snapshot(tmp_path, fx["good"].parent) == before, "a failed run created or changed a file"
    assert SECRET not in all_text(tmp_path)


# --------------------------------------------------------------------------------------------
# Bad inputs of one command
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BadLine:
    """A bad command line (``{out}``: an empty output folder; ``{name}``: a fixture).

    Attributes:
        existing: Files created in ``{out}`` before the run (content ``OLD``), which must be
            unchanged after it.
    """

    id: str
    what: str
    argv: tuple[str, ...]
    keywords: tuple[str, ...]
    status: int = 2
    existing: tuple[str, ...] = ()


LOCK = ("lock", P3, "--joint", "joint1", "--at", "0", "--out")

LINES = [
    # -- lock ---------------------------------------------------------------------------------
    BadLine(
        "lock-unknown-joint",
        "--joint: not an arm joint",
        ("lock", P3, "--joint", "joint9", "--at", "0", "--out", "{out}/locked.urdf"),
        ("'joint9'", "not a joint", "did you mean"),
    ),
    BadLine(
        "lock-at-outside-limits",
        "--at outside the joint's limits",
        ("lock", P3, "--joint", "joint1", "--at", "9", "--out", "{out}/locked.urdf"),
        ("outside its limits", "--allow-outside-limits"),
    ),
    BadLine(
        "lock-at-nan",
        "--at nan",
        ("lock", P3, "--joint", "joint1", "--at", "nan", "--out", "{out}/locked.urdf"),
        ("--at", "finite"),
    ),
    BadLine(
        "lock-at-inf",
        "--at inf",
        ("lock", P3, "--joint", "joint1", "--at", "inf", "--out", "{out}/locked.urdf"),
        ("--at", "finite"),
    ),
    BadLine(
        "lock-out-under-a-file",
        "--out FILE/sub/x.urdf (its folder cannot exist)",
        (*LOCK, "{afile}/sub/locked.urdf"),
        ("folder", "does not exist"),
    ),
    BadLine(
        "lock-out-missing-folder",
        "--out in a folder that does not exist",
        (*LOCK, "{out}/nowhere/locked.urdf"),
        ("folder", "does not exist"),
    ),
    BadLine("lock-out-is-a-folder", "--out a folder", (*LOCK, "{out}"), ("directory|folder",)),
    BadLine(
        "lock-out-exists",
        "--out an existing file, no --force",
        (*LOCK, "{out}/locked.urdf"),
        ("exists", "--force"),
        existing=("locked.urdf",),
    ),
    # -- optimize -------------------------------------------------------------------------------
    BadLine(
        "optimize-effort-zero",
        "--effort 0",
        ("optimize", P3, "--effort", "0"),
        ("--effort", "positive"),
    ),
    BadLine(
        "optimize-effort-negative",
        "--effort -1",
        ("optimize", P3, "--effort", "-1"),
        ("--effort", "positive"),
    ),
    BadLine(
        "optimize-effort-nan",
        "--effort nan",
        ("optimize", P3, "--effort", "nan"),
        ("--effort", "positive"),
    ),
    BadLine(
        "optimize-target-unreachable",
        "--target out of reach",
        ("optimize", P3, "--effort", "0.05", "--target", "5,5,5"),
        ("no pose", "target", "within reach"),
    ),
    BadLine(
        "optimize-target-wrong-count",
        "--target with 2 values",
        ("optimize", P3, "--effort", "0.05", "--target", "1,2"),
        ("--target", "x,y,z"),
    ),
    BadLine(
        "optimize-target-nan",
        "--target nan,0,0",
        ("optimize", P3, "--effort", "0.05", "--target", "nan,0,0"),
        ("--target", "finite"),
    ),
    BadLine(
        "optimize-target-not-numbers",
        "--target a,b,c",
        ("optimize", P3, "--effort", "0.05", "--target", "a,b,c"),
        ("--target", "numbers"),
    ),
    BadLine(
        "optimize-objective-unknown",
        "--objective bogus",
        ("optimize", P3, "--effort", "0.05", "--objective", "bogus"),
        ("--objective", "worst-case"),
    ),
    BadLine(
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
    BadLine(
        "optimize-out-under-a-file",
        "--out FILE/sub",
        ("optimize", P3, "--effort", "0.05", "--out", "{afile}/sub"),
        ("cannot create the output folder",),
    ),
    BadLine(
        "optimize-out-exists",
        "--out folder holding the result, no --force",
        ("optimize", P3, "--effort", "0.05", "--out", "{out}"),
        ("exists", "--force"),
        existing=("planar_3r_best_pose.json",),
    ),
    # -- compare --------------------------------------------------------------------------------
    BadLine(
        "compare-out-under-a-file",
        "--out FILE/sub",
        ("compare", P3, "--out", "{afile}/sub"),
        ("cannot create the output folder",),
    ),
    BadLine(
        "compare-out-exists",
        "--out folder holding the figure, no --force",
        ("compare", P3, "--out", "{out}"),
        ("exists", "--force"),
        existing=("planar_3r_compare.png",),
    ),
    BadLine(
        "compare-best-effort-zero",
        "--pose best --effort 0",
        ("compare", P3, "--pose", "best", "--effort", "0"),
        ("--effort", "positive"),
    ),
    BadLine(
        "compare-best-and-q",
        "--pose best with --q",
        ("compare", P3, "--pose", "best", "--q", "0,0,0"),
        ("not both",),
    ),
    # -- audit: workspace and outputs -------------------------------------------------------
    BadLine(
        "audit-out-without-samples",
        "--out at a single pose",
        ("audit", P3, "--out", "{out}"),
        ("--out goes with",),
    ),
    BadLine(
        "audit-samples-and-trajectory",
        "--samples with --trajectory",
        ("audit", P3, "--samples", "4", "--trajectory", "{t_good}"),
        ("not both",),
    ),
    BadLine(
        "audit-samples-zero",
        "--samples 0",
        ("audit", P3, "--samples", "0"),
        ("--samples", "at least 1"),
    ),
    BadLine(
        "audit-samples-threshold-nan",
        "--samples 4 --threshold nan",
        ("audit", P3, "--samples", "4", "--threshold", "nan"),
        ("--threshold", "finite"),
    ),
    BadLine(
        "audit-samples-failures-n",
        "--samples 4 --failures 3 --out DIR",
        ("audit", P3, "--samples", "4", "--failures", "3", "--out", "{out}"),
        ("failures", "between 1 and n - 1"),
    ),
    BadLine(
        "audit-samples-out-under-a-file",
        "--samples 4 --out FILE/sub",
        ("audit", P3, "--samples", "4", "--out", "{afile}/sub"),
        ("cannot create the output folder",),
    ),
    BadLine(
        "audit-samples-out-exists",
        "--samples --out: the CSV exists, no --force",
        ("audit", P3, "--samples", "4", "--out", "{out}"),
        ("exists", "--force"),
        existing=("planar_3r_workspace.csv",),
    ),
    BadLine(
        "audit-samples-png-exists",
        "--samples --out: only the PNG exists (the CSV must not be written either)",
        ("audit", P3, "--samples", "4", "--out", "{out}"),
        ("exists", "--force"),
        existing=("planar_3r_workspace.png",),
    ),
    # -- audit: trajectory CSV --------------------------------------------------------------
    BadLine(
        "trajectory-missing-file",
        "--trajectory: no such file",
        ("audit", P3, "--trajectory", "{out}/none.csv", "--out", "{out}"),
        ("cannot read trajectory", "no such file"),
    ),
    BadLine(
        "trajectory-folder",
        "--trajectory: a folder",
        ("audit", P3, "--trajectory", "{t_folder}", "--out", "{out}"),
        ("directory|folder",),
    ),
    BadLine(
        "trajectory-missing-column",
        "CSV without a column for joint3",
        ("audit", P3, "--trajectory", "{t_missing}", "--out", "{out}"),
        ("no column for joint 'joint3'",),
    ),
    BadLine(
        "trajectory-unknown-column",
        "CSV with a column 'elbow'",
        ("audit", P3, "--trajectory", "{t_unknown}", "--out", "{out}"),
        ("unknown column 'elbow'", "joint1, joint2, joint3"),
    ),
    BadLine(
        "trajectory-non-numeric",
        "CSV with a cell 'abc'",
        ("audit", P3, "--trajectory", "{t_nonnumeric}", "--out", "{out}"),
        ("line 2", "'joint2'", "not a number"),
    ),
    BadLine(
        "trajectory-empty",
        "empty CSV",
        ("audit", P3, "--trajectory", "{t_empty}", "--out", "{out}"),
        ("empty", "header"),
    ),
    BadLine(
        "trajectory-header-only",
        "CSV with a header and no rows",
        ("audit", P3, "--trajectory", "{t_header}", "--out", "{out}"),
        ("no rows",),
    ),
    BadLine(
        "trajectory-nan",
        "CSV with a cell 'nan'",
        ("audit", P3, "--trajectory", "{t_nan}", "--out", "{out}"),
        ("nan",),
    ),
    BadLine(
        "trajectory-outside-limits",
        "CSV row outside the joint limits",
        ("audit", P3, "--trajectory", "{t_outside}", "--out", "{out}"),
        ("outside its limits", "--allow-outside-limits"),
    ),
    BadLine(
        "trajectory-short-row",
        "CSV row with fewer cells than the header",
        ("audit", P3, "--trajectory", "{t_short}", "--out", "{out}"),
        ("line 2", "2 cells"),
    ),
    BadLine(
        "trajectory-column-twice",
        "CSV naming a column twice",
        ("audit", P3, "--trajectory", "{t_twice}", "--out", "{out}"),
        ("twice",),
    ),
    BadLine(
        "trajectory-not-utf8",
        "CSV bytes that are not UTF-8",
        ("audit", P3, "--trajectory", "{t_notutf8}", "--out", "{out}"),
        ("utf-8",),
    ),
    BadLine(
        "trajectory-out-exists",
        "--trajectory --out: the figure exists, no --force",
        ("audit", P3, "--trajectory", "{t_good}", "--out", "{out}"),
        ("exists", "--force"),
        existing=("planar_3r_trajectory.png",),
    ),
    # -- design ---------------------------------------------------------------------------------
    BadLine("design-m-equals-n", "design 3 3 (m >= n)", ("design", "3", "3"), ("1 <= m < n",)),
    BadLine("design-m-zero", "design 0 4 (m < 1)", ("design", "0", "4"), ("1 <= m < n",)),
    BadLine("design-m-above-n", "design 4 3 (m > n)", ("design", "4", "3"), ("1 <= m < n",)),
    BadLine(
        "design-not-integer",
        "design a 3",
        ("design", "a", "3"),
        ("'m'", "not a valid integer"),
    ),
    BadLine(
        "design-failures-zero",
        "design 2 3 --failures 0",
        ("design", "2", "3", "--failures", "0"),
        ("failures", "between 1 and n - 1"),
    ),
    BadLine(
        "design-failures-n",
        "design 2 3 --failures 3",
        ("design", "2", "3", "--failures", "3"),
        ("failures", "between 1 and n - 1"),
    ),
    BadLine("design-tol-zero", "design --tol 0", ("design", "2", "3", "--tol", "0"), ("tol",)),
    BadLine(
        "design-max-sweeps-zero",
        "design --max-sweeps 0",
        ("design", "2", "3", "--max-sweeps", "0"),
        ("max_sweeps",),
    ),
    BadLine(
        "design-no-convergence",
        "design 2 3 --max-sweeps 1 --tol 1e-300 (not an input error: status 1)",
        ("design", "2", "3", "--max-sweeps", "1", "--tol", "1e-300"),
        ("did not converge", "raise max_sweeps"),
        status=1,
    ),
    # -- atlas, paper, robots, the group ------------------------------------------------------
    BadLine(
        "atlas-unknown-robot",
        "atlas --robots bogus",
        ("atlas", "--robots", "bogus", "--out", "{out}"),
        ("unknown robot 'bogus'", "planar_3r"),
    ),
    BadLine(
        "atlas-close-robot-name",
        "atlas --robots planar3r",
        ("atlas", "--robots", "planar3r", "--out", "{out}"),
        ("did you mean 'planar_3r'",),
    ),
    BadLine(
        "atlas-out-under-a-file",
        "atlas --out FILE/sub",
        ("atlas", "--robots", P3, "--out", "{afile}/sub"),
        ("cannot create the output folder",),
    ),
    BadLine(
        "atlas-out-exists",
        "atlas --out: atlas.md exists, no --force",
        ("atlas", "--robots", P3, "--out", "{out}"),
        ("atlas.md exists", "--force"),
        existing=("atlas.md",),
    ),
    BadLine(
        "atlas-json-exists",
        "atlas --out: only atlas.json exists (atlas.md must not be written either)",
        ("atlas", "--robots", P3, "--out", "{out}"),
        ("atlas.json exists", "--force"),
        existing=("atlas.json",),
    ),
    BadLine("paper-max-n", "paper --max-n 1", ("paper", "--max-n", "1"), ("--max-n", "2<=x")),
    BadLine("robots-bad-option", "robots --bogus", ("robots", "--bogus"), ("no such option",)),
    BadLine("unknown-command", "ftarm bogus", ("bogus",), ("no such command 'bogus'",)),
]

if HAS_SHOW:
    SHOW = ("show", P3, "--lock", "1", "--html")
    LINES += [
        BadLine(
            "show-lock-unknown",
            "--lock: not an arm joint",
            ("show", P3, "--lock", "joint9", "--html", "{out}/show.html"),
            ("'joint9'", "not a joint", "did you mean"),
        ),
        BadLine(
            "show-lock-number",
            "--lock 9 (3 joints)",
            ("show", P3, "--lock", "9", "--html", "{out}/show.html"),
            ("joints 1 to 3",),
        ),
        BadLine(
            "show-lock-missing",
            "no --lock and no --all",
            ("show", P3, "--html", "{out}/show.html"),
            ("--lock",),
        ),
        BadLine(
            "show-html-under-a-file",
            "--html FILE/sub/x.html",
            (*SHOW, "{afile}/sub/show.html"),
            ("folder", "does not exist"),
        ),
        BadLine("show-html-folder", "--html a folder", (*SHOW, "{out}"), ("directory|folder",)),
        BadLine(
            "show-html-exists",
            "--html an existing file, no --force",
            (*SHOW, "{out}/show.html"),
            ("exists", "--force"),
            existing=("show.html",),
        ),
        BadLine(
            "show-force-without-html",
            "--force without --html",
            ("show", P3, "--lock", "1", "--force"),
            ("--force goes with --html",),
        ),
        BadLine(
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
        # -- synthesize ----------------------------------------------------------------------
        BadLine(
            "synthesize-too-few-joints",
            "synthesize --joints not above the task dimension",
            ("synthesize", "--task", "pose", "--joints", "6", "--out", "{out}/arm"),
            ("more than 6 joints", "at least 7"),
        ),
        BadLine(
            "synthesize-unsupported-task",
            "synthesize --task orientation (not supported)",
            ("synthesize", "--task", "orientation", "--joints", "5", "--out", "{out}/arm"),
            ("planar, planar-pose, position, pose",),
        ),
        BadLine(
            "synthesize-reach-zero",
            "synthesize --reach 0",
            ("synthesize", "--task", "planar", "--joints", "3", "--reach", "0", "--out", "{out}/a"),
            ("--reach", "positive"),
        ),
        BadLine(
            "synthesize-folder-exists",
            "synthesize --out an existing folder without --force",
            ("synthesize", "--task", "planar", "--joints", "3", "--out", "{out}"),
            ("exists", "--force"),
        ),
        BadLine(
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


@pytest.mark.parametrize("bad", [pytest.param(b, id=b.id) for b in LINES])
def test_command_input(
    bad: BadLine,
    fx: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    monkeypatch.chdir(tmp_path)
    for name in bad.existing:
        (out / name).write_text("OLD\n")
    argv = expand(bad.argv, fx, out)
    before = snapshot(tmp_path, fx["good"].parent)
    status, stdout, stderr = run(capsys, argv)
    assert_clean_error(argv, status, stdout, stderr, bad.status, bad.keywords)
    assert snapshot(tmp_path, fx["good"].parent) == before, "a failed run created or changed a file"
    for name in bad.existing:
        assert (out / name).read_text() == "OLD\n"


# --------------------------------------------------------------------------------------------
# How mimic joints, floating bases and limits are treated; --force; --debug; internal errors
# --------------------------------------------------------------------------------------------


def _audit_json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    import json

    status, out, err = run(capsys, ["audit", *argv, "--json"])
    assert status == 0, err
    return json.loads(out)


def test_mimic_joints_are_locked(fx: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    payload = _audit_json(capsys, "--urdf", str(fx["mimic"]))
    assert payload["joint_names"] == ["j1", "j2", "j3"]


def test_floating_base_is_locked(fx: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    payload = _audit_json(capsys, "--urdf", str(fx["floating"]))
    assert payload["joint_names"] == ["j1", "j2", "j3"]
    assert payload["tip"] == "tip"


def test_outside_limits_accepted_with_the_flag(capsys: pytest.CaptureFixture[str]) -> None:
    payload = _audit_json(capsys, P3, "--q", "0,0,9", "--allow-outside-limits")
    assert payload["q"] == pytest.approx([0.0, 0.0, 9.0])


def test_force_replaces_an_existing_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    dest = tmp_path / "locked.urdf"
    dest.write_text("OLD\n")
    status, out, err = run(capsys, [*LOCK, str(dest), "--force"])
    assert status == 0, err
    assert "<robot" in dest.read_text()


def test_debug_shows_the_exception(fx: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (
        ["--debug", "audit", "--urdf", str(fx["missing"])],
        ["audit", "--urdf", str(fx["missing"]), "--debug"],
    ):
        with pytest.raises(ftarm.ModelError, match="does not exist"):
            main(argv)


def test_internal_error_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import ftarm.registry

    def broken() -> None:
        raise RuntimeError("first line\nsecond line")

    monkeypatch.setattr(ftarm.registry, "registry", broken)
    argv = ["robots"]
    status, out, err = run(capsys, argv)
    line = assert_clean_error_any(argv, status, out, err, expected=1)
    assert "internal error" in line and "--debug" in line


def assert_clean_error_any(argv: list[str], status: int, out: str, err: str, expected: int) -> str:
    """The one-line rules without the 'not an internal error' rule."""
    context = f"\n$ ftarm {' '.join(argv)}\nstatus {status}\nstderr {err!r}"
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err, context
    assert len(lines) == 1 and lines[0].startswith("ftarm: error: "), context
    assert status == expected, context
    assert out == "", context
    return lines[0]


# --------------------------------------------------------------------------------------------
# Atomic writes
# --------------------------------------------------------------------------------------------


WRITERS = {
    "lock": (["lock", P3, "--joint", "joint2", "--at", "0.5", "--out", "{out}/locked.urdf"]),
    "optimize": (["optimize", P3, "--effort", "0.05", "--out", "{out}"]),
    "audit-samples": (["audit", P3, "--samples", "8", "--out", "{out}"]),
    "audit-trajectory": (["audit", P3, "--trajectory", "{t_good}", "--out", "{out}"]),
    "compare": (["compare", P3, "--out", "{out}"]),
    "atlas": (["atlas", "--robots", P3, "--out", "{out}"]),
}
if HAS_SHOW:
    WRITERS["show"] = ["show", P3, "--lock", "2", "--html", "{out}/show.html"]


@pytest.mark.parametrize("name", list(WRITERS))
def test_every_file_is_written_atomically(
    name: str,
    fx: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Each output file appears by a rename of a temporary file in the same folder."""
    out = tmp_path / "out"
    out.mkdir()
    monkeypatch.chdir(tmp_path)
    renamed: list[tuple[Path, Path]] = []
    original = os.replace

    def replace(src, dst, *args, **kwargs):  # type: ignore[no-untyped-def]
        renamed.append((Path(src).resolve(), Path(dst).resolve()))
        return original(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", replace)
    argv = expand(tuple(WRITERS[name]), fx, out)
    status, stdout, stderr = run(capsys, argv)
    assert status == 0, stderr
    written = [p.resolve() for p in tmp_path.rglob("*") if p.is_file()]
    assert written, "the command wrote nothing"
    for path in written:
        assert any(dst == path and src.parent == path.parent for src, dst in renamed), (
            f"{path.name} was not written by a rename from its folder"
        )
    assert not [p for p in written if p.name.endswith(".part")]


def test_interrupted_write_keeps_the_old_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import ftarm.files

    dest = tmp_path / "locked.urdf"
    dest.write_text("OLD\n")

    def interrupted(fd: int) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(ftarm.files.os, "fsync", interrupted)
    argv = [*LOCK, str(dest), "--force"]
    status, out, err = run(capsys, argv)
    line = assert_clean_error_any(argv, status, out, err, expected=1)
    assert "interrupted" in line
    assert dest.read_text() == "OLD\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["locked.urdf"]


# --------------------------------------------------------------------------------------------
# The library: one hierarchy, one-line messages
# --------------------------------------------------------------------------------------------


def test_every_exception_derives_from_ftarm_error() -> None:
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


def _library_cases() -> list:
    arm = lambda: ftarm.load_arm(P3)  # noqa: E731
    return [
        (
            "givens-start-not-orthogonal",
            lambda: ftarm.givens_design(3, 4, start=np.ones((4, 4))),
            ftarm.NotOrthogonalError,
            "not orthogonal",
        ),
        (
            "givens-start-wrong-shape",
            lambda: ftarm.givens_design(3, 4, start=np.eye(3)),
            ftarm.InvalidInputError,
            "4 x 4",
        ),
        (
            "givens-start-nan",
            lambda: ftarm.givens_design(3, 4, start=np.full((4, 4), np.nan)),
            ftarm.InvalidInputError,
            "nan",
        ),
        (
            "givens-m-equals-n",
            lambda: ftarm.givens_design(4, 4),
            ftarm.InvalidInputError,
            "1 <= m < n",
        ),
        (
            "givens-no-convergence",
            lambda: ftarm.givens_design(2, 3, max_sweeps=1, tol=1e-300),
            ftarm.ConvergenceError,
            "did not converge",
        ),
        (
            "fault-tolerance-nan",
            lambda: ftarm.fault_tolerance(np.array([[1.0, np.nan, 0.0], [0.0, 1.0, 1.0]])),
            ftarm.InvalidInputError,
            "nan",
        ),
        (
            "fault-tolerance-not-numeric",
            lambda: ftarm.fault_tolerance("abc"),
            ftarm.InvalidInputError,
            "numeric",
        ),
        (
            "fault-tolerance-failures-zero",
            lambda: ftarm.fault_tolerance(np.ones((2, 3)), 0),
            ftarm.InvalidInputError,
            "between 1 and n - 1",
        ),
        (
            "too-many-subsets",
            lambda: ftarm.fault_tolerance(np.ones((2, 30)), 15),
            ftarm.TooManySubsetsError,
            "max_subsets",
        ),
        (
            "load-arm-unknown",
            lambda: ftarm.load_arm("planar3r"),
            ftarm.RobotNotFoundError,
            "did you mean 'planar_3r'",
        ),
        (
            "load-arm-bad-task",
            lambda: ftarm.load_arm(P3, task="planer"),
            ftarm.InvalidInputError,
            "did you mean 'planar'",
        ),
        (
            "check-q-wrong-length",
            lambda: arm().check_q([0.0, 0.0]),
            ftarm.InvalidInputError,
            "3 values",
        ),
        (
            "check-q-outside-limits",
            lambda: arm().check_q([0.0, 0.0, 9.0]),
            ftarm.InvalidInputError,
            "outside its limits",
        ),
        (
            "resolve-task-length-zero",
            lambda: ftarm.resolve_task("pose", 0),
            ftarm.InvalidInputError,
            "positive",
        ),
    ]


@pytest.mark.parametrize(
    ("call", "cls", "words"), [pytest.param(*c[1:], id=c[0]) for c in _library_cases()]
)
def test_library_error(call: Callable[[], object], cls: type, words: str) -> None:
    with pytest.raises(ftarm.FtarmError) as info:
        call()
    assert isinstance(info.value, cls), type(info.value)
    message = str(info.value)
    assert "\n" not in message and message.strip()
    assert words.lower() in message.lower(), message


# --------------------------------------------------------------------------------------------
# At the process level (a few real processes)
# --------------------------------------------------------------------------------------------


def _process(*argv: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "ftarm", *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )


@pytest.mark.parametrize(
    ("argv", "status", "words"),
    [
        pytest.param(("audit", "--urdf", "{missing}"), 2, "does not exist", id="urdf-missing"),
        pytest.param(
            ("lock", "--urdf", "{xxe}", "--joint", "j1", "--at", "0", "--out", "{out}/locked.urdf"),
            2,
            "doctype",
            id="urdf-xxe",
        ),
        pytest.param(("compare", P3, "--q", "nan,0,0"), 2, "nan", id="q-nan"),
        pytest.param(("design", "3", "3"), 2, "1 <= m < n", id="design-m-equals-n"),
    ],
)
def test_process_level(
    argv: tuple[str, ...], status: int, words: str, fx: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    args = expand(argv, fx, out)
    proc = _process(*args, cwd=tmp_path)
    assert_clean_error(args, proc.returncode, proc.stdout, proc.stderr, status, (words,))
    assert not list(out.iterdir())
    assert SECRET not in all_text(tmp_path)


def test_process_debug_shows_a_traceback(fx: dict[str, Path], tmp_path: Path) -> None:
    proc = _process("--debug", "audit", "--urdf", str(fx["missing"]), cwd=tmp_path)
    assert proc.returncode != 0
    assert "Traceback" in proc.stderr and "ModelError" in proc.stderr
