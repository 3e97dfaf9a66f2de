"""The notebooks in ``notebooks/`` are committed with their outputs, and those outputs are what
the notebooks compute today.

The fast tests read the committed files: every code cell was run, in order, without an error;
the outputs hold what each notebook is about; and they name no folder of the machine that
made them. The slow test runs each notebook again, top to bottom in a fresh kernel, the way
``scripts/docs/notebooks.py`` makes the committed outputs (its :func:`execute`), and compares
the new outputs with the committed ones, cell by cell:

- text (streams, and the plain text of results and displays) after :func:`normalise`: this
  machine's folders become placeholders, memory addresses ``0x…``;
- numbers in that text to a stated precision (:func:`same_number`): equal within
  :data:`RTOL` relative or :data:`ATOL` absolute (rounding noise near zero), or, for a number
  printed with decimals, within one unit of its last printed digit (a rounding that went the
  other way);
- images and embedded pages (``<iframe>``) by count only.

When a change moves the outputs on purpose, regenerate them with
``python scripts/docs/notebooks.py [NAME ...]``.
"""

from __future__ import annotations

import importlib.util
import math
import re
import sys
import sysconfig
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

nbformat = pytest.importorskip("nbformat")
pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
SCRIPT = ROOT / "scripts" / "docs" / "notebooks.py"

#: Relative and absolute tolerance of a number in the outputs.
RTOL = 1e-6
ATOL = 1e-12

#: Text each notebook's outputs must contain, and the figures it draws.
EXPECTED: dict[str, tuple[tuple[str, ...], int]] = {
    "01_paper_examples.ipynb": (("sqrt(1/3) = 0.577350269190", "0.707106781187", "holds"), 2),
    "02_panda_audit.ipynb": (("panda_joint4", "worst case 0.0000", "efficiency"), 3),
    "03_locked_joint_scenarios.ipynb": (("<iframe", "srcdoc=", "max tracking error"), 0),
    "04_where_to_work.ipynb": (("best cell: centre", "inside the cube: True", "reachable"), 2),
    "05_bring_your_own_arm.ipynb": (
        (
            "$(find kuka_kr6_support)",
            "ROS package 'kuka_kr6_support' is taken to be $RTB/",
            "notes: ()",
            "cell: default floor through the base",
            "tool point at",
            "inside the cube: True",
            "failure tolerant",
            "checked by forward kinematics: True",
        ),
        1,
    ),
    "06_pink_circle.ipynb": (
        (
            "start: worst case 0.0939",
            "pink with the task  smallest worst case",
            "waypoints  alone: waypoints  densely",
            "(floor 0.001)",
        ),
        1,
    ),
}

_NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?!\w)")
_ADDRESS = re.compile(r"\b0x[0-9a-fA-F]{4,}\b")
_SPACES = re.compile(r"[ \t]+")


def machine_folders() -> dict[str, str]:
    """This machine's folders that outputs must not name, and their placeholders."""
    folders = {
        str(ROOT): "<project>",
        sys.prefix: "<prefix>",
        sys.base_prefix: "<base-prefix>",
        sysconfig.get_paths()["purelib"]: "<site-packages>",
        sysconfig.get_paths()["platlib"]: "<site-packages>",
        tempfile.gettempdir(): "<tmp>",
        str(Path.home()): "<home>",
    }
    return {k: v for k, v in folders.items() if len(k) > 1}  # never the root folder "/"


def normalise(text: str) -> str:
    """The text with this machine's folders as placeholders (longest first) and memory
    addresses as ``0x…``."""
    for folder, placeholder in sorted(machine_folders().items(), key=lambda kv: -len(kv[0])):
        text = text.replace(folder, placeholder)
    return _ADDRESS.sub("0x…", text)


def _last_digit(token: str) -> float | None:
    """One unit of the last printed digit of a number printed with decimals, else ``None``."""
    mantissa, _, exponent = token.lower().partition("e")
    if "." not in mantissa:
        return None
    decimals = len(mantissa.split(".")[1])
    return 10.0 ** (int(exponent or 0) - decimals)


def same_number(stored: str, fresh: str) -> bool:
    """Whether two printed numbers agree (the module's docstring states the precision)."""
    a, b = float(stored), float(fresh)
    if math.isclose(a, b, rel_tol=RTOL, abs_tol=ATOL):
        return True
    units = [u for u in (_last_digit(stored), _last_digit(fresh)) if u is not None]
    return len(units) == 2 and abs(a - b) <= max(units) * (1 + 1e-9)


def _words(text: str) -> list[str]:
    """The text between the numbers, runs of spaces as one (columns move with the digits)."""
    return [_SPACES.sub(" ", part) for part in _NUMBER.split(text)]


def agrees(stored: str, fresh: str) -> bool:
    """Whether two normalised texts are the same words and the same numbers to the precision."""
    if _words(stored) != _words(fresh):
        return False
    numbers = zip(_NUMBER.findall(stored), _NUMBER.findall(fresh), strict=True)
    return all(same_number(s, f) for s, f in numbers)


def text_difference(stored: str, fresh: str) -> str | None:
    """Where two normalised texts differ beyond the precision (``None``: they agree)."""
    if agrees(stored, fresh):
        return None
    s_lines, f_lines = stored.splitlines(), fresh.splitlines()
    for k, (s_line, f_line) in enumerate(zip(s_lines, f_lines, strict=False)):
        if not agrees(s_line, f_line):
            return f"line {k + 1}:\n  committed: {s_line}\n  now:       {f_line}"
    k = min(len(s_lines), len(f_lines))
    return f"{len(s_lines)} lines committed, {len(f_lines)} now; from line {k + 1}"


@dataclass
class CellOutputs:
    """What one code cell showed: texts in order, figures and embedded pages counted."""

    texts: list[str] = field(default_factory=list)
    figures: int = 0
    pages: int = 0
    errors: list[str] = field(default_factory=list)


def cell_outputs(cell: Any) -> CellOutputs:
    """The outputs of a code cell. Each stream's text is joined over the cell (the kernel may
    split it into pieces anywhere); stdout first, then stderr, then the rich outputs."""
    out = CellOutputs()
    streams: dict[str, str] = {"stdout": "", "stderr": ""}
    rich: list[str] = []
    for item in cell.get("outputs", []):
        kind = item.output_type
        if kind == "stream":
            streams[item.name] = streams.get(item.name, "") + item.text
        elif kind == "error":
            out.errors.append(f"{item.ename}: {item.evalue}")
        elif kind in ("display_data", "execute_result"):
            data = item.get("data", {})
            out.figures += "image/png" in data
            page = str(data.get("text/html", ""))
            if "<iframe" in page:
                out.pages += 1
            elif page:
                rich.append(page)
            if "text/plain" in data:
                rich.append(str(data["text/plain"]))
    out.texts = [f"<{name}>\n{text}" for name, text in streams.items() if text] + rich
    return out


def notebook_text(nb: Any) -> tuple[str, int]:
    """All text of the code cells' outputs (HTML included), and the number of PNG figures."""
    texts: list[str] = []
    figures = 0
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        for item in cell.get("outputs", []):
            if item.output_type == "stream":
                texts.append(item.text)
            elif item.output_type in ("display_data", "execute_result"):
                data = item.get("data", {})
                texts.extend(str(data[k]) for k in ("text/plain", "text/html") if k in data)
                figures += "image/png" in data
    return "\n".join(texts), figures


def code_cells(nb: Any) -> list[Any]:
    return [c for c in nb.cells if c.cell_type == "code"]


def test_every_notebook_is_tested() -> None:
    assert sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")) == sorted(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_notebook_committed_with_outputs(name: str) -> None:
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    nbformat.validate(nb)
    assert nb.metadata["kernelspec"]["name"] == "python3"
    code = code_cells(nb)
    assert code
    # Run top to bottom once: every cell, in order, as a fresh run numbers them.
    assert [c.execution_count for c in code] == list(range(1, len(code) + 1))
    for k, cell in enumerate(code):
        assert cell_outputs(cell).errors == [], f"{name}: code cell {k + 1} stored an error"
        assert "execution" not in cell.metadata, f"{name}: timings stored (run the script)"
    text, figures = notebook_text(nb)
    needles, drawn = EXPECTED[name]
    for needle in needles:
        assert needle in text, f"{name}: no output contains {needle!r}"
    assert figures == drawn, f"{name}: {figures} figures stored, expected {drawn}"
    assert "Traceback" not in text


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_stored_outputs_name_no_folder_of_this_machine(name: str) -> None:
    text, _ = notebook_text(nbformat.read(NOTEBOOKS / name, as_version=4))
    for folder in machine_folders():
        assert folder not in text, f"{name}: an output names {folder}"
    for marker in ("site-packages", "/tmp/", "/home/"):
        assert marker not in text, f"{name}: an output names a folder ({marker!r})"


def test_numbers_are_compared_to_the_stated_precision() -> None:
    same = "worst case 0.3231 at [1.5, -2], 24 cubes."
    assert text_difference(same, same) is None
    assert text_difference("0.3231", "0.3232") is None  # one unit of the last printed digit
    assert text_difference("0.3231", "0.3233") is not None
    assert text_difference("1.0000001", "1.0000002") is None  # within RTOL
    assert text_difference("24 cubes", "23 cubes") is not None  # integers: no digit allowance
    assert text_difference("N_i 1.3e-32", "N_i 5.3e-33") is None  # rounding noise, below ATOL
    assert text_difference("tip tool0", "tip tool1") is not None  # names are words, not numbers
    assert text_difference("joint_a1 0.5", "joint_a2 0.5") is not None
    assert text_difference("q = [ 1.36  -2.1]", "q = [ 1.361 -2.1]") is None  # columns move
    assert text_difference("a\nb 1.0\nc", "a\nb 2.0\nc") == (
        "line 2:\n  committed: b 1.0\n  now:       b 2.0"
    )
    home = str(Path.home())
    assert normalise(f"at {home}/x, object at 0x7f3a2b1c") == "at <home>/x, object at 0x…"


def test_outputs_are_read_per_cell() -> None:
    cell = nbformat.v4.new_code_cell("")
    cell.outputs = [
        nbformat.v4.new_output("stream", name="stdout", text="a 1"),
        nbformat.v4.new_output("stream", name="stderr", text="warn"),
        nbformat.v4.new_output("stream", name="stdout", text=".5\n"),
        nbformat.v4.new_output(
            "display_data", data={"image/png": "iVBO", "text/plain": "<Figure size 6x3>"}
        ),
        nbformat.v4.new_output("display_data", data={"text/html": "<iframe srcdoc='x'>"}),
    ]
    out = cell_outputs(cell)
    assert out.texts == ["<stdout>\na 1.5\n", "<stderr>\nwarn", "<Figure size 6x3>"]
    assert (out.figures, out.pages, out.errors) == (1, 1, [])


@pytest.fixture(scope="module")
def script() -> Any:
    spec = importlib.util.spec_from_file_location("docs_notebooks", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


#: The Python the stored outputs were made with (``scripts/docs/notebooks.py`` in the dev
#: environment, CI's first job). Other Pythons resolve other NumPy and SciPy releases, whose
#: searches may end at another pose of the same value: there each notebook must run without
#: error, draw the same figures and print its expected text, not repeat every digit.
STORED_WITH = (3, 11)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_notebook_runs_and_matches_its_outputs(name: str, script: Any) -> None:
    stored = nbformat.read(NOTEBOOKS / name, as_version=4)
    fresh = script.execute(NOTEBOOKS / name)  # raises CellExecutionError on any cell error
    old, new = code_cells(stored), code_cells(fresh)
    assert [c.source for c in old] == [c.source for c in new]
    if sys.version_info[:2] != STORED_WITH:
        text, figures = notebook_text(fresh)
        needles, count = EXPECTED[name]
        assert all(needle in text for needle in needles), name
        assert all(cell_outputs(c).errors == [] for c in new), name
        assert figures == count, f"{name}: figures"
        return
    hint = f"regenerate with: python scripts/docs/notebooks.py {name}"
    for k, (a, b) in enumerate(zip(old, new, strict=True)):
        was, now = cell_outputs(a), cell_outputs(b)
        where = f"{name}, code cell {k + 1}"
        assert now.errors == [], f"{where}: {now.errors}"
        assert (now.figures, now.pages) == (was.figures, was.pages), f"{where}: figures, pages"
        assert len(now.texts) == len(was.texts), (
            f"{where}: {len(now.texts)} text outputs, committed {len(was.texts)}; {hint}"
        )
        for s, f in zip(was.texts, now.texts, strict=True):
            diff = text_difference(normalise(s), normalise(f))
            assert diff is None, f"{where} differs from the committed outputs ({hint}):\n{diff}"
