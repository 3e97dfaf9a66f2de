"""Regenerate the README's screenshots of ``ftarm show`` (one per scene type) in docs/img/.

Run: python scripts/screenshots.py [--out docs/img]

Each scene is exported as a self-contained page and rendered in headless Chromium (Debian:
``apt-get install chromium``); the PNGs are written atomically.

* ``show_lock.png``: the Panda at its ready pose with ``panda_joint4`` locked
  (``ftarm show panda --lock panda_joint4``).
* ``show_all.png``: a frame of ``ftarm show panda --all`` (the failure of ``panda_joint6``).
* ``show_circle.png``: a frame of ``ftarm show panda --lock panda_joint4 --motion circle``.
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ftarm import viewer
from ftarm.arm import load_arm

ROOT = Path(__file__).resolve().parent.parent


def _scenes() -> dict[str, tuple[Callable[[Any], object], str]]:
    arm = load_arm("panda")
    q = arm.pose("ready")
    return {
        "show_lock": (lambda viz: viewer.show_locked_joint(viz, arm, q, "panda_joint4"), ""),
        # 2 s per joint: t = 11 s is the sixth joint's failure
        "show_all": (lambda viz: viewer.animate_all_failures(viz, arm, q), "t=11"),
        # a quarter of the 4 s turn
        "show_circle": (lambda viz: viewer.animate_circle(viz, arm, q, "panda_joint4"), "t=1"),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "img")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ftarm-screenshots-") as tmp:
        for name, (build, fragment) in _scenes().items():
            viz = viewer.offline_visualizer()
            build(viz)
            page = viewer.export_html(viz, Path(tmp, f"{name}.html"))
            png = viewer.screenshot(page, args.out / f"{name}.png", fragment=fragment)
            print(f"wrote {png}")


if __name__ == "__main__":
    main()
