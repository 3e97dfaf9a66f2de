"""The machinery of the reliability table: case types, fixture files, runners, the page.

The table itself is :mod:`reliability_cases`. Both ``tests/test_reliability.py`` and
``scripts/docs/reliability_page.py`` use this module, so a case runs the same way in the test suite
and when docs/reliability.md is regenerated; nothing here depends on pytest.

Kinds of case:

* :class:`Bad`: a bad ROBOT input, run with every command that takes one;
* :class:`Line`: one bad command line;
* :class:`Lib`: a library call that must raise a given :class:`ftarm.FtarmError` subclass;
* :class:`Proc`: a real ``python -m ftarm`` process (signals, resource limits, ...);
* :class:`Check`: a behaviour that must hold (a function that asserts), described in words.

Every in-process failing run must give exactly one line on stderr starting with
``ftarm: error:``, the documented exit status, no traceback, nothing on stdout, words naming the
problem, and no new, changed or removed file or folder (:func:`check_refused`).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import re
import sys
import tempfile
import textwrap
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

#: Content of a private file that bad URDFs and meshes try to pull in.
SECRET = "TOPSECRET-c4f1e9-do-not-leak"

#: Commands that take ROBOT | --urdf and the shared robot options.
ROBOT_COMMANDS = ("audit", "lock", "optimize", "compare", "show", "inspect")
#: Commands that take --pose / --q / --allow-outside-limits.
POSE_COMMANDS = ("audit", "compare", "show")
#: Commands that take --failures for an arm.
FAILURE_COMMANDS = ("audit", "optimize")

#: Longest message shown on the page; longer ones are cut at "…".
PAGE_WIDTH = 240


# --------------------------------------------------------------------------------------------
# Fixture files
# --------------------------------------------------------------------------------------------


@dataclass
class Fixtures:
    """The fixture files of a run of the table.

    Attributes:
        folder: Where the files are (``<tmp>`` on the page).
        files: Fixture paths by name (``{name}`` in a case's arguments).
        scratch: Where each case gets its own working folder.
    """

    folder: Path
    files: dict[str, Path]
    scratch: Path

    def __getitem__(self, name: str) -> Path:
        return self.files[name]

    def work(self) -> Path:
        """A fresh working folder for one case, holding an empty ``out`` folder."""
        work = Path(tempfile.mkdtemp(dir=self.scratch))
        (work / "out").mkdir()
        return work


Writer = Callable[[Path], dict[str, Path]]

#: Functions that write fixture files into a folder; each returns the files by name.
WRITERS: list[Writer] = []


def fixture_writer(func: Writer) -> Writer:
    """Register a function that writes fixture files (used by :func:`make_fixtures`)."""
    WRITERS.append(func)
    return func


def make_fixtures(folder: Path) -> Fixtures:
    """Write every registered fixture into ``folder`` (and compile the batch kernels).

    After an install the first batch command says that it compiles the kernels; the cases
    look at what a run says about its input, so the kernels are compiled before they run.
    """
    from ftarm._kernels import kernels_cached, warm_up

    if not kernels_cached():
        warm_up()
    folder.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    for writer in WRITERS:
        files.update(writer(folder))
    scratch = folder.parent / f"{folder.name}-work"
    scratch.mkdir(exist_ok=True)
    return Fixtures(folder=folder, files=files, scratch=scratch)


# --------------------------------------------------------------------------------------------
# Case types
# --------------------------------------------------------------------------------------------

Setup = Callable[[Fixtures, contextlib.ExitStack], None]


@dataclass(frozen=True)
class Bad:
    """A bad input for the commands that take ROBOT.

    Attributes:
        id: Test id (``test_robot_input_matrix[ID-COMMAND]``).
        what: What is wrong, for the page.
        args: ROBOT / --urdf and options; ``{name}`` is a fixture path.
        keywords: Words the message must contain (``a|b``: either).
        commands: The commands that accept the input.
        status: Documented exit status.
        setup: Called before the run (patches are undone after it).
    """

    id: str
    what: str
    args: tuple[str, ...]
    keywords: tuple[str, ...]
    commands: tuple[str, ...] = ROBOT_COMMANDS
    status: int = 2
    setup: Setup | None = None


@dataclass(frozen=True)
class Line:
    """A bad command line (``{out}``: an empty output folder; ``{name}``: a fixture).

    Attributes:
        id: Test id (``test_command_input[ID]``).
        what: What is wrong, for the page.
        argv: The arguments after ``ftarm``.
        keywords: Words the message must contain (``a|b``: either).
        status: Documented exit status.
        existing: Files created in ``{out}`` before the run (content ``OLD``), which must be
            unchanged after it; a name ending in ``/`` is a folder.
        setup: Called before the run (patches are undone after it).
        progress: Progress notes the command may print on stderr before its error (each a
            whole line, exactly); any other line breaks the one-line rule.
    """

    id: str
    what: str
    argv: tuple[str, ...]
    keywords: tuple[str, ...]
    status: int = 2
    existing: tuple[str, ...] = ()
    setup: Setup | None = None
    progress: tuple[str, ...] = ()


@dataclass(frozen=True)
class Lib:
    """A library call that must raise.

    Attributes:
        id: Test id (``test_library_error[ID]``).
        shown: The call as the page shows it.
        call: Makes the call.
        raises: The :class:`ftarm.FtarmError` subclass it must raise.
        keywords: Words the message must contain (``a|b``: either).
        what: What is wrong, for the page (default: a library call).
    """

    id: str
    shown: str
    call: Callable[[Fixtures], object]
    raises: type
    keywords: tuple[str, ...]
    what: str = "a library call"


@dataclass(frozen=True)
class Outcome:
    """What a run printed: its exit status and its one message line (normalised).

    Attributes:
        status: Exit status (for a library call, the class's exit status).
        line: The message, placeholders for the temporary folders.
        args: The case's own arguments as run, with the same placeholders.
    """

    status: int
    line: str
    args: str = ""


@dataclass(frozen=True)
class Proc:
    """A real ``python -m ftarm`` process.

    Attributes:
        id: Test id (``test_process[ID]``).
        what: What is tried, for the page.
        shown: The command line as the page shows it.
        run: Runs it in a working folder, checks what it must, returns the outcome.
    """

    id: str
    what: str
    shown: str
    run: Callable[[Fixtures, Path], Outcome]


@dataclass(frozen=True)
class Check:
    """A behaviour that must hold.

    Attributes:
        id: Test id (``test_check[ID]``).
        what: What is tried, for the page.
        does: What ftarm does, for the page.
        check: Asserts it, given the fixtures and a working folder.
    """

    id: str
    what: str
    does: str
    check: Callable[[Fixtures, Path], None]


Case = Bad | Line | Lib | Proc | Check


@dataclass(frozen=True)
class Section:
    """A class of problems: a heading, what ftarm does about them, and the cases.

    Attributes:
        key: Short name.
        title: Heading on the page.
        text: What ftarm does, one paragraph (markdown).
        cases: The cases.
    """

    key: str
    title: str
    text: str
    cases: tuple[Case, ...] = field(default_factory=tuple)


# --------------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------------


@contextlib.contextmanager
def chdir(path: Path) -> Iterator[None]:
    """Work in ``path`` for a while (``contextlib.chdir`` is Python 3.11+)."""
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


@contextlib.contextmanager
def _descriptors() -> Iterator[list[str]]:
    """What compiled code writes to file descriptors 1 and 2 inside the block (not sys.*)."""
    caught: list[str] = []
    with tempfile.TemporaryFile() as fo, tempfile.TemporaryFile() as fe:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(1), os.dup(2)]
        os.dup2(fo.fileno(), 1)
        os.dup2(fe.fileno(), 2)
        try:
            yield caught
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            for handle in (fo, fe):
                handle.seek(0)
                caught.append(handle.read().decode("utf-8", "replace"))


def call_main(argv: Sequence[str]) -> tuple[int, str, str]:
    """Run ``ftarm ARGV`` in-process; return (exit status, stdout, stderr).

    Both Python's streams and the file descriptors are watched, so that a line a compiled
    library prints by itself (Pinocchio's URDF parser does) shows in what the case checks.
    """
    from ftarm.cli import main

    out, err = io.StringIO(), io.StringIO()
    with _descriptors() as raw, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(list(argv))
    return status, raw[0] + out.getvalue(), raw[1] + err.getvalue()


def snapshot(*folders: Path) -> dict[str, str]:
    """Every file and folder under ``folders``, with a hash of each file's content."""
    entries = {}
    for folder in folders:
        for path in sorted(folder.rglob("*")):
            if path.is_symlink():
                entries[str(path)] = "link:" + os.readlink(path)
            elif path.is_dir():
                entries[str(path)] = "folder"
            else:
                entries[str(path)] = _signature(path)
    return entries


#: Files larger than this [bytes] are compared by size and modification time, not read (the
#: sparse fixtures of several GiB).
_HASHED = 16 * 2**20


def _signature(path: Path) -> str:
    """A file's content hash, or its size and modification time when it is large."""
    try:
        info = path.stat()
        if info.st_size > _HASHED:
            return f"large:{info.st_size}:{info.st_mtime_ns}"
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return "<unreadable>"


def all_text(*folders: Path) -> str:
    """The text of every regular file under ``folders`` (the secret's own file excepted)."""
    parts = []
    for folder in folders:
        for path in folder.rglob("*"):
            if path.is_file() and not path.is_symlink() and path.name != "secret.txt":
                with contextlib.suppress(OSError), path.open("rb") as handle:
                    # a sparse fixture of several GiB is read only as far as ftarm would
                    parts.append(handle.read(_HASHED).decode("utf-8", "replace"))
    return "\n".join(parts)


def expand(args: Sequence[str], fx: Fixtures, out: Path) -> list[str]:
    """Fill ``{name}`` (a fixture) and ``{out}`` (the output folder) into the arguments."""
    names = {k: str(v) for k, v in fx.files.items()}
    names["out"] = str(out)
    return [a.format_map(names) for a in args]


def command_line(command: str, args: list[str], out: Path) -> list[str]:
    """``command`` with a robot case's arguments and the options it needs to run at all."""
    joint = "joint1" if args[:1] == ["planar_3r"] else "j1"
    extra = {
        "audit": ["--json"],
        "lock": ["--joint", joint, "--at", "0", "--out", str(out / "locked.urdf")],
        "optimize": ["--effort", "0.05", "--out", str(out), "--json"],
        "compare": ["--out", str(out), "--json"],
        "show": ["--lock", "1", "--html", str(out / "show.html")],
        "inspect": ["--json"],
    }[command]
    return [command, *args, *extra]


@dataclass(frozen=True)
class Run:
    """An in-process run and what it did to the files."""

    argv: list[str]
    status: int
    stdout: str
    stderr: str
    work: Path
    changed: list[str]
    leaked: bool


def run_refused(
    fx: Fixtures,
    argv: Sequence[str],
    *,
    setup: Setup | None = None,
    existing: Sequence[str] = (),
    command: str | None = None,
) -> Run:
    """Run a command line that must be refused, in a fresh working folder; watch the files."""
    work = fx.work()
    out = work / "out"
    for name in existing:
        if name.endswith("/"):
            (out / name).mkdir()
        else:
            (out / name).write_text("OLD\n")
    args = expand(argv, fx, out)
    if command is not None:
        args = command_line(command, args, out)
    before = snapshot(work, fx.folder)
    with contextlib.ExitStack() as stack:
        if setup is not None:
            setup(fx, stack)
        stack.enter_context(chdir(work))
        status, stdout, stderr = call_main(args)
    after = snapshot(work, fx.folder)
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    for name in existing:
        if not name.endswith("/") and (out / name).read_text() != "OLD\n":
            changed.append(str(out / name))
    leaked = SECRET in stdout or SECRET in stderr or SECRET in all_text(work)
    return Run(args, status, stdout, stderr, work, changed, leaked)


def message_line(
    argv: Sequence[str], status: int, out: str, err: str, expected: int, *, internal: bool = False
) -> str:
    """The one-line rules of a failed run; return the line. ``internal`` allows internal errors."""
    context = f"\n$ ftarm {' '.join(argv)}\nstatus {status}\nstderr {err!r}\nstdout {out[:400]!r}"
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and "Traceback" not in out, context
    assert len(lines) == 1, "stderr must be exactly one line" + context
    line = lines[0]
    assert line.startswith("ftarm: error: "), context
    assert len(line) > len("ftarm: error: ") + 5, context
    if not internal:
        assert "internal error" not in line, (
            "an input error must not be an internal error" + context
        )
    assert status == expected, f"exit status {status}, expected {expected}" + context
    assert out == "", "nothing on stdout for a failed run" + context
    return line.removeprefix("ftarm: error: ")


def assert_keywords(line: str, keywords: Sequence[str]) -> None:
    """Each keyword (``a|b``: either) appears in ``line``, case-insensitively."""
    low = line.lower()
    for keyword in keywords:
        assert any(k.lower() in low for k in keyword.split("|")), (
            f"message does not mention {keyword!r}: {line!r}"
        )


def check_refused(
    run: Run, expected: int, keywords: Sequence[str], progress: Sequence[str] = ()
) -> str:
    """Every rule of a refused run; return its message line."""
    stderr = "".join(
        line for line in run.stderr.splitlines(keepends=True) if line.rstrip("\n") not in progress
    )
    line = message_line(run.argv, run.status, run.stdout, stderr, expected)
    assert_keywords(line, keywords)
    assert not run.changed, f"a refused run created, changed or removed files: {run.changed}"
    assert not run.leaked, "the secret leaked"
    return line


def normalise(text: str, fx: Fixtures, work: Path | None = None) -> str:
    """A message as the page shows it: fixture and working folders replaced by placeholders."""
    if work is not None:
        text = text.replace(str(work / "out"), "<out>").replace(str(work), "<work>")
    text = text.replace(str(fx.folder), "<tmp>")
    text = text.replace(sys.prefix, "<venv>")
    return re.sub(r"\s+", " ", text).strip()


def run_bad(fx: Fixtures, bad: Bad, command: str) -> Outcome:
    """Run one robot-input case with one command and check every rule."""
    run = run_refused(fx, bad.args, setup=bad.setup, command=command)
    line = check_refused(run, bad.status, bad.keywords)
    shown = _args(expand(bad.args, fx, run.work / "out"))
    return Outcome(run.status, normalise(line, fx, run.work), normalise(shown, fx, run.work))


def run_line(fx: Fixtures, case: Line) -> Outcome:
    """Run one bad command line and check every rule."""
    run = run_refused(fx, case.argv, setup=case.setup, existing=case.existing)
    line = check_refused(run, case.status, case.keywords, case.progress)
    shown = "ftarm " + _args(run.argv)
    return Outcome(run.status, normalise(line, fx, run.work), normalise(shown, fx, run.work))


def run_lib(fx: Fixtures, case: Lib) -> Outcome:
    """Make one library call and check that it raises the documented class, in one line."""
    import ftarm

    try:
        case.call(fx)
    except ftarm.FtarmError as exc:
        assert isinstance(exc, case.raises), f"{type(exc).__name__} is not a {case.raises}"
        message = str(exc)
        assert "\n" not in message and message.strip(), message
        assert_keywords(message, case.keywords)
        return Outcome(exc.exit_status, normalise(f"{type(exc).__name__}: {message}", fx))
    raise AssertionError(f"{case.shown} did not raise {case.raises.__name__}")


def run_case(fx: Fixtures, case: Case) -> dict[str, Outcome]:
    """Run any case; return its outcomes by key (``ID`` or ``ID-COMMAND``)."""
    if isinstance(case, Bad):
        return {f"{case.id}-{c}": run_bad(fx, case, c) for c in case.commands}
    if isinstance(case, Line):
        return {case.id: run_line(fx, case)}
    if isinstance(case, Lib):
        return {case.id: run_lib(fx, case)}
    if isinstance(case, Proc):
        return {case.id: case.run(fx, fx.work())}
    case.check(fx, fx.work())
    return {}


# --------------------------------------------------------------------------------------------
# The page
# --------------------------------------------------------------------------------------------


def _code(text: str) -> str:
    """Text in a markdown code span inside a table cell."""
    if len(text) > PAGE_WIDTH:
        text = text[: PAGE_WIDTH - 1].rstrip() + "…"
    return "`" + text.replace("|", "\\|").replace("`", "'") + "`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _args(args: Sequence[str]) -> str:
    shown = [a if a and " " not in a else repr(a) for a in args]
    return " ".join(shown) or "(none)"


def _by_command(outcomes: dict[str, Outcome], case: Bad) -> tuple[str, str]:
    """The message and status cells of a robot case, grouped by command where they differ."""
    groups: dict[tuple[int, str], list[str]] = {}
    for command in case.commands:
        o = outcomes[f"{case.id}-{command}"]
        groups.setdefault((o.status, o.line), []).append(command)
    if len(groups) == 1:
        ((status, line),) = groups
        return _code(line), str(status)
    says = "; ".join(f"{', '.join(cmds)}: {_code(line)}" for (_, line), cmds in groups.items())
    statuses: dict[int, list[str]] = {}
    for (status, _), cmds in groups.items():
        statuses.setdefault(status, []).extend(cmds)
    if len(statuses) == 1:
        return says, str(next(iter(statuses)))
    return says, "; ".join(f"{s} ({', '.join(c)})" for s, c in statuses.items())


def _row(case: Case, outcomes: dict[str, Outcome]) -> str:
    """One row of a section's table: the case, the run, what ftarm says or does, exit, test."""
    if isinstance(case, Bad):
        says, status = _by_command(outcomes, case)
        shown = outcomes[f"{case.id}-{case.commands[0]}"].args
        run = f"{_code(shown)} with {', '.join(case.commands)}"
        test = f"`test_robot_input_matrix[{case.id}-*]`"
        return f"| {_cell(case.what)} | {run} | {says} | {status} | {test} |"
    if isinstance(case, Check):
        return f"| {_cell(case.what)} | | {_cell(case.does)} | | `test_check[{case.id}]` |"
    o = outcomes[case.id]
    if isinstance(case, Line):
        return (
            f"| {_cell(case.what)} | {_code(o.args)} | {_code(o.line)} | {o.status} "
            f"| `test_command_input[{case.id}]` |"
        )
    if isinstance(case, Lib):
        return (
            f"| {_cell(case.what)} | {_code(case.shown)} | {_code(o.line)} | {o.status} "
            f"| `test_library_error[{case.id}]` |"
        )
    said = _code(o.line) if o.line else "(nothing)"
    return (
        f"| {_cell(case.what)} | {_code(case.shown)} | {said} | {o.status} "
        f"| `test_process[{case.id}]` |"
    )


def render_section(section: Section, outcomes: dict[str, Outcome]) -> list[str]:
    """The markdown of one section: its heading, its text and a table of its cases in order."""
    text = textwrap.fill(" ".join(section.text.split()), width=96, break_on_hyphens=False)
    out = [f"### {section.title}", "", text, ""]
    out += [
        "| case | run | what ftarm says or does | exit | test |",
        "|---|---|---|---|---|",
    ]
    out += [_row(case, outcomes) for case in section.cases]
    return [*out, ""]


def render_page(head: str, sections: Sequence[Section], outcomes: dict[str, Outcome]) -> str:
    """docs/reliability.md: ``head`` (the rules), then every section of the table."""
    lines = [head.rstrip(), ""]
    for section in sections:
        lines += render_section(section, outcomes)
    return "\n".join(lines).rstrip() + "\n"


def outcome_keys(case: Case) -> list[str]:
    """The keys :func:`run_case` returns for ``case``."""
    if isinstance(case, Bad):
        return [f"{case.id}-{c}" for c in case.commands]
    if isinstance(case, Check):
        return []
    return [case.id]
