"""Regenerate docs/reliability.md from the reliability table, with the messages of real runs.

    python scripts/docs/reliability_page.py           # run every case, rewrite the page
    python scripts/docs/reliability_page.py --check   # exit 1 if the committed page is stale

The table is tests/reliability_cases.py; every case runs exactly as in the test suite
(tests/test_reliability.py), and a case that fails its checks stops the script: the page only
ever documents behaviour that holds. Takes about a minute (real processes included).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))

import reliability_cases  # noqa: E402
from reliability_kit import make_fixtures, render_page, run_case  # noqa: E402

PAGE = ROOT / "docs" / "reliability.md"


def generate() -> str:
    """Run every case of the table and render the page."""
    outcomes = {}
    with tempfile.TemporaryDirectory(prefix="ftarm-reliability-") as tmp:
        fx = make_fixtures(Path(tmp) / "fixtures")
        for case in reliability_cases.all_cases():
            try:
                outcomes.update(run_case(fx, case))
            except AssertionError as exc:
                raise SystemExit(f"case {case.id} fails its checks: {exc}") from None
        # the unreadable fixture is chmod 000; give it back so that the folder can be removed
        fx["unreadable"].chmod(0o644)
    return render_page(reliability_cases.HEAD, reliability_cases.SECTIONS, outcomes)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="fail if the page is stale")
    args = parser.parse_args()
    page = generate()
    if args.check:
        committed = PAGE.read_text(encoding="utf-8") if PAGE.exists() else ""
        if committed != page:
            print(f"{PAGE} is stale; run: python scripts/docs/reliability_page.py", file=sys.stderr)
            return 1
        print(f"{PAGE} is up to date")
        return 0
    PAGE.write_text(page, encoding="utf-8")
    print(f"wrote {PAGE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
