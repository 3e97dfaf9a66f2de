"""Regenerate every generated file of the docs, each by the command that owns it.

Run: python scripts/docs/regenerate.py [--only NAME[,NAME...]] [--list]

The files, and what makes them (the tests that fail when one is stale are named):

- ``cli``: the option tables of docs/cli.md (``python -m ftarm.cli.reference docs/cli.md``;
  tests/cli/test_cli_reference.py);
- ``reliability``: docs/reliability.md (scripts/docs/reliability_page.py, a minute;
  tests/test_reliability.py);
- ``atlas``: docs/atlas.md and docs/atlas.json (``ftarm atlas --force``, every registry arm in
  every task: minutes; tests/audit/test_atlas.py);
- ``screenshots``: docs/img/show_*.png and synth_pose7.png (scripts/docs/screenshots.py,
  Debian's Chromium);
- ``reach``: docs/img/reach_panda.png and plan_panda.png (scripts/bench/bench_reach.py
  --figures docs/img, a minute or two);
- ``map``: docs/img/map.png, the README's map command (minutes);
- ``notebooks``: the outputs of notebooks/*.ipynb (scripts/docs/notebooks.py, a few minutes;
  tests/test_notebooks.py).

Each step runs in its own process from the project's root and stops the script when it fails.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PY = sys.executable

#: The README's map command (its figure is docs/img/map.png).
MAP_ARGS = [
    "map", "panda", "--task", "position", "--region", "-0.1:0.9,-0.6:0.6,0:0.9",
    "--cube-size", "0.1", "--force",
]  # fmt: skip


#: Only the parts of scripts/bench/bench_reach.py that draw the README's two figures.
REACH_ARGS = ["--skip-verdicts", "--skip-plain", "--skip-path", "--figures", "docs/img"]


def _map() -> None:
    with tempfile.TemporaryDirectory(prefix="ftarm-map-") as out:
        _run([PY, "-m", "ftarm", *MAP_ARGS, "--out", out])
        shutil.copyfile(Path(out) / "panda_map.png", ROOT / "docs" / "img" / "map.png")


STEPS = {
    "cli": lambda: _run([PY, "-m", "ftarm.cli.reference", "docs/cli.md"]),
    "reliability": lambda: _run([PY, "scripts/docs/reliability_page.py"]),
    "atlas": lambda: _run([PY, "-m", "ftarm", "atlas", "--force"]),
    "screenshots": lambda: _run([PY, "scripts/docs/screenshots.py"]),
    "reach": lambda: _run([PY, "scripts/bench/bench_reach.py", *REACH_ARGS]),
    "map": _map,
    "notebooks": lambda: _run([PY, "scripts/docs/notebooks.py"]),
}


def _run(cmd: list[str]) -> None:
    print("$", " ".join(cmd[1:] if cmd[0] == PY else cmd), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", help=f"Comma-separated steps (of {', '.join(STEPS)}).")
    parser.add_argument("--list", action="store_true", help="List the steps and exit.")
    args = parser.parse_args()
    if args.list:
        print("\n".join(STEPS))
        return 0
    chosen = list(STEPS) if args.only is None else [s.strip() for s in args.only.split(",")]
    unknown = [s for s in chosen if s not in STEPS]
    if unknown:
        parser.error(f"unknown step {unknown[0]!r}; valid: {', '.join(STEPS)}")
    for step in chosen:
        try:
            STEPS[step]()
        except subprocess.CalledProcessError as exc:
            print(f"regenerate: step {step} failed (status {exc.returncode})", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
