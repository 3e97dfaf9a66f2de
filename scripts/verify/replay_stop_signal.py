"""Replay the reliability test of a stop signal to a workspace audit many times.

Run: python scripts/verify/replay_stop_signal.py [--signal SIGTERM] [--runs 25]
(with the Python whose ftarm is to be tried: the runs use ``sys.executable``)

Each run starts ``ftarm audit panda --samples 3000000 --out new`` with the test's own
``spawn`` (``tests/reliability_cases.py``: from a parent that blocks the stop signals), waits
until the CSV's temporary file holds 100 kB, sends the signal and waits. A run is right
when it ends with 128 + N. For a wrong one it prints every thread's signal masks, read at
the moment the signal was sent (/proc/PID/task/*/status), and the run's stderr. Rare
failures are the point: on Python 3.10, before ftarm.cli.stops re-raised recorded stops, 1
run in 12 to 25 finished the audit and exited 0.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))
from reliability_cases import spawn


def _masks(pid: int) -> list[tuple[str, str, str, str]]:
    """(thread, SigBlk, SigIgn, SigCgt) of every thread of ``pid``."""
    rows = []
    for task in sorted(Path(f"/proc/{pid}/task").iterdir()):
        fields = dict(
            line.split(":\t", 1)
            for line in (task / "status").read_text().splitlines()
            if ":\t" in line
        )
        rows.append(
            (task.name, fields["SigBlk"].strip(), fields["SigIgn"].strip(), fields["SigCgt"])
        )
    return rows


def _one(sig: int, work: Path) -> tuple[int, float, list[tuple[str, ...]]]:
    """One run: its status, the seconds from the signal to its end, the masks at the signal."""
    proc = spawn("audit", "panda", "--samples", "3000000", "--out", "new", cwd=work)
    out = work / "new"
    while True:
        parts = list(out.glob(".*.part")) if out.exists() else []
        if parts and parts[0].stat().st_size > 100_000:
            break
        if proc.poll() is not None:
            raise SystemExit(f"ftarm ended ({proc.returncode}) before writing its CSV")
        time.sleep(0.05)
    masks = _masks(proc.pid)
    sent = time.monotonic()
    os.kill(proc.pid, sig)
    status = proc.wait(600)
    return status, time.monotonic() - sent, masks


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--signal", default="SIGTERM", choices=("SIGINT", "SIGTERM", "SIGHUP"))
    parser.add_argument("--runs", type=int, default=25)
    args = parser.parse_args()
    sig = getattr(signal, args.signal)
    wrong = 0
    for k in range(args.runs):
        work = Path(tempfile.mkdtemp(prefix="ftarm-replay-"))
        try:
            status, seconds, masks = _one(sig, work)
            right = status == 128 + sig
            wrong += not right
            print(f"run {k}: status {status} after {seconds:.2f} s {'' if right else 'WRONG'}")
            if not right:
                for row in masks:
                    print("   thread {}: SigBlk {} SigIgn {} SigCgt {}".format(*row))
                print((work / "stderr.txt").read_text())
        finally:
            shutil.rmtree(work, ignore_errors=True)
    print(f"{args.runs - wrong} of {args.runs} runs ended with {128 + sig}")
    return 1 if wrong else 0


if __name__ == "__main__":
    raise SystemExit(main())
