"""An independent, brute-force evaluation of a planar 3R arm's failure-tolerant workspace.

Run: python scripts/verify/verify_limits.py RESULT.json [--cube-size 0.01] [--steps 3000]
     [--lock-angles 241] [--urdf robots/planar_3r/planar_3r.urdf]

RESULT.json is what ``ftarm limits planar_3r --json`` prints (its ``limits`` and ``area``). The
link lengths are read from the URDF's joint origins (xml, no ftarm). Nothing of ftarm's evaluator
is used: no annulus, no acos, no 2R inverse kinematics. Instead, on a grid of square centres:

- healthy: forward kinematics of a ``--steps`` x ``--steps`` grid of (q2, q3) in the box gives the
  point F = l1 + l2 e^{iq2} + l3 e^{i(q2+q3)} in link 1's frame; a target p is reachable when some
  F has |F| within the grid's radial step of |p| and arg p - arg F within [lo1, hi1] (within the
  grid's angular step);
- joint k locked at each of ``--lock-angles`` angles of its range: the joints left turn a full
  circle, so a target is reachable when its distance from the free base joint is within a step of
  some distance the free elbow gives (a scan of ``--steps`` elbow angles by forward kinematics).

A target counts when it passes every test; the area is their number times the square. Prints the
brute-force area and ftarm's, and exits 1 if they differ by more than 2 %.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def link_lengths(urdf: Path) -> tuple[float, float, float]:
    """l1, l2, l3 [m]: the x offsets of joint2, joint3 and the tip joint (a chain along x)."""
    joints = ET.parse(urdf).getroot().findall("joint")
    xs = [float(j.find("origin").get("xyz").split()[0]) for j in joints]  # type: ignore[union-attr]
    return xs[1], xs[2], xs[3]


def radial_hit(radius: np.ndarray, table: np.ndarray, tol: float) -> np.ndarray:
    """Whether each radius is within ``tol`` of some value of ``table``."""
    table = np.sort(table)
    i = np.clip(np.searchsorted(table, radius), 1, len(table) - 1)
    return np.minimum(np.abs(table[i] - radius), np.abs(table[i - 1] - radius)) <= tol


def healthy(p: np.ndarray, links: tuple[float, ...], lo: list[float], hi: list[float], steps: int):
    """Targets reachable with every joint in the box (forward kinematics of a (q2, q3) grid)."""
    q2, q3 = np.meshgrid(np.linspace(lo[1], hi[1], steps), np.linspace(lo[2], hi[2], steps))
    F = (links[0] + links[1] * np.exp(1j * q2) + links[2] * np.exp(1j * (q2 + q3))).ravel()
    radius, angle = np.abs(F), np.angle(F)
    order = np.argsort(radius)
    radius, angle = radius[order], angle[order]
    h = max(hi[1] - lo[1], hi[2] - lo[2], 1e-9) / (steps - 1)
    tol = (links[1] + 2 * links[2]) * h / 2  # the nearest grid point moves F at most this
    r, heading = np.abs(p[:, 0] + 1j * p[:, 1]), np.angle(p[:, 0] + 1j * p[:, 1])
    out = np.zeros(len(p), dtype=bool)
    a, b = np.searchsorted(radius, r - tol), np.searchsorted(radius, r + tol)
    width = hi[0] - lo[0]
    for i in np.nonzero(b > a)[0]:
        need = heading[i] - angle[a[i] : b[i]]  # the q1 that puts this F on the target
        slack = tol / max(r[i], 1e-9)
        offset = np.mod(need - lo[0] + slack, 2 * math.pi) - slack
        out[i] = width >= 2 * math.pi or bool(np.any(offset <= width + slack))
    return out


def survives(p: np.ndarray, links: tuple[float, ...], joint: int, angles: np.ndarray, steps: int):
    """Targets reachable with ``joint`` locked at every one of ``angles`` (the others free)."""
    elbow = np.linspace(-math.pi, math.pi, steps)
    tol = max(links) * math.pi / (steps - 1)  # half an elbow step moves the tip at most this
    out = np.ones(len(p), dtype=bool)
    z = p[:, 0] + 1j * p[:, 1]
    for theta in angles:
        if joint == 0:  # base joint 2 at l1 e^{iθ}, elbow joint 3
            table = np.abs(links[1] + links[2] * np.exp(1j * elbow))
            radius = np.abs(z - links[0] * np.exp(1j * theta))
        elif joint == 1:  # base joint 1, elbow joint 3 on the rigid links 1-2
            table = np.abs(
                links[0] + links[1] * np.exp(1j * theta) + links[2] * np.exp(1j * (theta + elbow))
            )
            radius = np.abs(z)
        else:  # base joint 1, elbow joint 2 carrying the rigid links 2-3
            table = np.abs(
                links[0] + links[1] * np.exp(1j * elbow) + links[2] * np.exp(1j * (elbow + theta))
            )
            radius = np.abs(z)
        out &= radial_hit(radius, table, tol)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("result", help="ftarm limits --json output")
    parser.add_argument("--cube-size", type=float, default=0.01)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--lock-angles", type=int, default=241)
    parser.add_argument("--urdf", default=str(ROOT / "robots/planar_3r/planar_3r.urdf"))
    args = parser.parse_args()
    result = json.loads(Path(args.result).read_text())
    names = list(result["limits"])
    lo = [result["limits"][n][0] for n in names]
    hi = [result["limits"][n][1] for n in names]
    lengths = link_lengths(Path(args.urdf))
    reach, s = sum(lengths), args.cube_size
    xs = np.arange(-reach + s / 2, reach, s)
    X, Y = np.meshgrid(xs, xs)
    p = np.stack([X.ravel(), Y.ravel()], axis=1)
    p = p[np.hypot(p[:, 0], p[:, 1]) <= reach]
    ok = healthy(p, lengths, lo, hi, args.steps)
    for joint in range(3):
        ok[ok] = survives(
            p[ok], lengths, joint, np.linspace(lo[joint], hi[joint], args.lock_angles), args.steps
        )
    area = float(ok.sum()) * s * s
    theirs = float(result["area"])
    diff = abs(area - theirs) / max(theirs, 1e-12)
    print(f"brute force: {area:.4f} m^2 ({int(ok.sum())} squares of {s} m); ftarm: {theirs:.4f}")
    print(f"relative difference {100 * diff:.2f} % ({'within' if diff <= 0.02 else 'beyond'} 2 %)")
    return 0 if diff <= 0.02 else 1


if __name__ == "__main__":
    sys.exit(main())
