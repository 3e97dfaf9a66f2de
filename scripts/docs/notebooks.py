"""Execute the notebooks in notebooks/ and write their outputs back into them.

Run: python scripts/docs/notebooks.py [NAME ...] [--list]

The notebooks are committed with their outputs, so that they read as documents; this script
makes those outputs (every notebook, or the ones named: ``05`` is enough for
``05_bring_your_own_arm.ipynb``).
Each notebook runs top to bottom in a fresh ``python3`` kernel (which jupyter_client starts
with this interpreter), from notebooks/ as its working folder, each cell within
:data:`CELL_TIMEOUT` seconds. A cell error stops the script and leaves that notebook as it
was. What a run adds besides the outputs is left out, so that a rerun changes only what the
notebook computes: no execution timings in the cells' metadata, and the notebook's
``language_info`` reduced to the language's name (no Python version).

tests/test_notebooks.py runs every notebook again the same way (:func:`execute`) and compares
its text outputs with the committed ones; run this script when a change moves them.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = ROOT / "notebooks"

#: Seconds any one cell may take.
CELL_TIMEOUT = 120


def notebook_paths(names: list[str] | None = None) -> list[Path]:
    """The notebooks, in name order, or those named (a file name, or the start of one: ``05``)."""
    every = sorted(NOTEBOOKS.glob("*.ipynb"))
    if not names:
        return every
    chosen = []
    for name in names:
        found = [p for p in every if p.name == name or p.name.startswith(name)]
        if len(found) != 1:
            valid = ", ".join(p.stem for p in every)
            what = "no notebook" if not found else "more than one notebook starts with"
            raise SystemExit(f"notebooks.py: {what} {name!r} (valid: {valid})")
        chosen.append(found[0])
    return chosen


def execute(path: Path) -> Any:
    """The notebook at ``path`` run top to bottom in a fresh kernel, with the run's volatile
    metadata removed (the file is not written).

    Raises:
        nbclient.exceptions.CellExecutionError: when a cell fails.
    """
    import nbclient
    import nbformat

    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(path.parent)}},
        record_timing=False,
    )
    client.execute()
    language = nb.metadata.get("language_info", {}).get("name", "python")
    nb.metadata["language_info"] = {"name": language}
    for cell in nb.cells:
        cell.metadata.pop("execution", None)
    return nb


def write(nb: Any, path: Path) -> None:
    """Write the notebook atomically (a temporary file beside it, then a rename)."""
    import nbformat

    nbformat.validate(nb)
    tmp = path.with_name(f".{path.name}.tmp")
    nbformat.write(nb, tmp)
    os.replace(tmp, path)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="Notebooks to run (default: every one).")
    parser.add_argument("--list", action="store_true", help="List the notebooks and exit.")
    args = parser.parse_args()
    paths = notebook_paths(args.names)
    if args.list:
        print("\n".join(p.name for p in paths))
        return 0
    from nbclient.exceptions import CellExecutionError

    for path in paths:
        print(f"running {path.relative_to(ROOT)}", flush=True)
        try:
            nb = execute(path)
        except CellExecutionError as exc:
            print(f"notebooks.py: {path.name} failed, left as it was:\n{exc}", file=sys.stderr)
            return 1
        write(nb, path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
