"""The notebooks in ``notebooks/`` run top to bottom and are committed without outputs.

Each notebook is executed in memory with nbclient (a fresh ``python3`` kernel, which
jupyter_client starts with the interpreter running the tests, a per-cell timeout); any cell
error raises ``CellExecutionError``. The executed copy is never written back. The same
notebooks also run under ``pytest --nbmake notebooks/``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"

#: Seconds any one cell may take.
CELL_TIMEOUT = 120

#: Text each notebook's outputs must contain, and whether it must draw figures.
EXPECTED: dict[str, tuple[tuple[str, ...], bool]] = {
    "01_paper_examples.ipynb": (("sqrt(1/3) = 0.577350269190", "0.707106781187", "holds"), True),
    "02_panda_audit.ipynb": (("panda_joint4", "worst case 0.0000", "efficiency"), True),
    "03_locked_joint_scenarios.ipynb": (("<iframe", "srcdoc=", "max tracking error"), False),
    "04_where_to_work.ipynb": (("best cell: centre", "inside the cube: True", "reachable"), True),
}


def _outputs(nb: Any) -> tuple[str, int]:
    """All text of the code cells' outputs, and the number of PNG figures."""
    texts: list[str] = []
    figures = 0
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        for out in cell.get("outputs", []):
            if out.output_type == "stream":
                texts.append(out.text)
            elif out.output_type in ("display_data", "execute_result"):
                data = out.get("data", {})
                texts.extend(str(data[k]) for k in ("text/plain", "text/html") if k in data)
                figures += "image/png" in data
    return "\n".join(texts), figures


def test_every_notebook_is_tested() -> None:
    assert sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")) == sorted(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_notebook_committed_without_outputs(name: str) -> None:
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    nbformat.validate(nb)
    assert nb.metadata["kernelspec"]["name"] == "python3"
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code
    for cell in code:
        assert cell.outputs == []
        assert cell.execution_count is None


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_notebook_runs_top_to_bottom(name: str) -> None:
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    client.execute()  # raises nbclient.exceptions.CellExecutionError on any cell error
    text, figures = _outputs(nb)
    needles, draws = EXPECTED[name]
    for needle in needles:
        assert needle in text, f"{name}: no output contains {needle!r}"
    if draws:
        assert figures >= 2, f"{name}: expected inline figures, got {figures}"
    assert "Traceback" not in text
