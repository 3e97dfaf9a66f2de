"""Regenerate the README's screenshots of ``ftarm show`` (one per scene type) in docs/img/.

Run: python scripts/docs/screenshots.py [--out docs/img]

Each scene is exported as a self-contained page and rendered in headless Chromium (Debian:
``apt-get install chromium``); the PNGs are written atomically.

* ``show_lock.png``: the Panda at its ready pose with ``panda_joint4`` locked
  (``ftarm show panda --lock panda_joint4``).
* ``show_all.png``: a frame of ``ftarm show panda --all`` (the failure of ``panda_joint6``).
* ``show_circle.png``: a frame of ``ftarm show panda --lock panda_joint4 --motion circle``.
* ``synth_pose7.png``: the 7-joint arm of ``ftarm synthesize --task pose --joints 7`` at its
  nominal pose with ``joint4`` locked (``ftarm show DIR/arm.urdf --lock joint4 --scale 0.4``).

* ``show_limits_panda.png`` (only with ``--limits FILE``, a limits JSON of
  ``python scripts/bench/bench_limits.py --panda --out DIR``): the Panda's designed limits
  (``ftarm show panda --limits DIR/panda_limits.json``).

``--only NAME`` renders one of them.
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ftarm import viewer
from ftarm.arm.arm import load_arm

ROOT = Path(__file__).resolve().parents[2]


def _synthesized(folder: Path) -> Any:
    """The 7-joint pose arm of ``ftarm synthesize --task pose --joints 7``, written and loaded."""
    from ftarm.synthesis.builder import synthesize
    from ftarm.synthesis.writer import write_arm

    paths = write_arm(synthesize("pose", 7), folder / "arm7", command="scripts/docs/screenshots.py")
    return load_arm(str(paths["urdf"]))


def _scenes(folder: Path) -> dict[str, tuple[Callable[[Any], object], str]]:
    arm = load_arm("panda")
    q = arm.pose("ready")

    def synth(viz: Any) -> object:
        seven = _synthesized(folder)
        return viewer.show_locked_joint(viz, seven, seven.pose("nominal"), "joint4", scale=0.4)

    return {
        "synth_pose7": (synth, ""),
        "show_lock": (lambda viz: viewer.show_locked_joint(viz, arm, q, "panda_joint4"), ""),
        # 2 s per joint: t = 11 s is the sixth joint's failure
        "show_all": (lambda viz: viewer.animate_all_failures(viz, arm, q), "t=11"),
        # a quarter of the 4 s turn
        "show_circle": (lambda viz: viewer.animate_circle(viz, arm, q, "panda_joint4"), "t=1"),
    }


def _limits_scene(path: Path) -> Callable[[Any], object]:
    """The scene of ``ftarm show panda --limits PATH``: the arm at a tolerant cell's pose with
    the most narrowed joint locked, the tolerant cells and the ranges."""
    from ftarm.failure.limits_file import read_limits_file

    arm = load_arm("panda")
    design = read_limits_file(path, tuple(arm.joint_names))
    boxes = [
        viewer.JointBox(j, lo, hi, float(a), float(b))
        for (j, (lo, hi)), a, b in zip(
            design.limits.items(), arm.kin.lower, arm.kin.upper, strict=True
        )
    ]
    joint = min(boxes, key=lambda b: (b.upper - b.lower) / (b.limit_upper - b.limit_lower)).name

    def build(viz: Any) -> object:
        info = viewer.show_locked_joint(viz, arm, design.pose(), joint)
        viewer.draw_limits(
            viz, design.centres, design.tolerant, design.healthy, design.cube_size, boxes
        )
        return info

    return build


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "img")
    parser.add_argument("--only", help="render this scene only (e.g. synth_pose7)")
    parser.add_argument("--limits", type=Path, help="a limits JSON: adds show_limits_panda")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ftarm-screenshots-") as tmp:
        scenes = _scenes(Path(tmp))
        if args.limits is not None:
            scenes["show_limits_panda"] = (_limits_scene(args.limits), "")
        for name, (build, fragment) in scenes.items():
            if args.only is not None and name != args.only:
                continue
            viz = viewer.offline_visualizer()
            build(viz)
            page = viewer.export_html(viz, Path(tmp, f"{name}.html"))
            png = viewer.screenshot(page, args.out / f"{name}.png", fragment=fragment)
            print(f"wrote {png}")


if __name__ == "__main__":
    main()
