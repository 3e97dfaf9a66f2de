"""Reliability: every case of the table in tests/reliability_cases.py, and the page made from it.

Each bad input must give one clear line, the documented exit status and no output; each
behaviour of the table must hold (see :mod:`reliability_kit` for the rules). The last test
renders docs/reliability.md from the table and the messages recorded here, and fails when the
committed page differs: regenerate it with ``python scripts/docs/reliability_page.py``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import reliability_cases
from reliability_kit import (
    Bad,
    Check,
    Fixtures,
    Lib,
    Line,
    Outcome,
    Proc,
    make_fixtures,
    outcome_keys,
    render_page,
    run_bad,
    run_case,
    run_lib,
    run_line,
)

PAGE = Path(__file__).resolve().parent.parent / "docs" / "reliability.md"

CASES = reliability_cases.all_cases()

#: Outcomes recorded by the tests of this module, reused by the page's test.
RECORDED: dict[str, Outcome] = {}


@pytest.fixture(scope="module")
def fx(tmp_path_factory: pytest.TempPathFactory) -> Fixtures:
    return make_fixtures(tmp_path_factory.mktemp("fixtures"))


def _of(kind: type) -> list:
    return [c for c in CASES if isinstance(c, kind)]


def test_case_ids_are_unique() -> None:
    keys = [k for c in CASES for k in ([c.id] if isinstance(c, Check) else outcome_keys(c))]
    assert len(keys) == len(set(keys))
    assert all(isinstance(c, (Bad, Line, Lib, Proc, Check)) for c in CASES)


@pytest.mark.parametrize(
    ("bad", "command"),
    [pytest.param(b, c, id=f"{b.id}-{c}") for b in _of(Bad) for c in b.commands],
)
def test_robot_input_matrix(bad: Bad, command: str, fx: Fixtures) -> None:
    RECORDED[f"{bad.id}-{command}"] = run_bad(fx, bad, command)


@pytest.mark.slow
@pytest.mark.parametrize("case", [pytest.param(c, id=c.id) for c in _of(Line)])
def test_command_input(case: Line, fx: Fixtures) -> None:
    RECORDED[case.id] = run_line(fx, case)


@pytest.mark.parametrize("case", [pytest.param(c, id=c.id) for c in _of(Lib)])
def test_library_error(case: Lib, fx: Fixtures) -> None:
    RECORDED[case.id] = run_lib(fx, case)


@pytest.mark.slow
@pytest.mark.parametrize("case", [pytest.param(c, id=c.id) for c in _of(Proc)])
def test_process(case: Proc, fx: Fixtures) -> None:
    RECORDED[case.id] = case.run(fx, fx.work())


@pytest.mark.slow
@pytest.mark.parametrize("case", [pytest.param(c, id=c.id) for c in _of(Check)])
def test_check(case: Check, fx: Fixtures) -> None:
    case.check(fx, fx.work())


def test_page_is_generated_from_the_table(fx: Fixtures) -> None:
    """docs/reliability.md is what the table renders to (cases not run above are run here)."""
    outcomes = dict(RECORDED)
    for case in CASES:
        if any(k not in outcomes for k in outcome_keys(case)):
            outcomes.update(run_case(fx, case))
    page = render_page(reliability_cases.HEAD, reliability_cases.SECTIONS, outcomes)
    committed = PAGE.read_text(encoding="utf-8") if PAGE.exists() else ""
    if page != committed:
        old, new = committed.splitlines(), page.splitlines()
        first = next(
            (i for i, (a, b) in enumerate(zip(old, new, strict=False)) if a != b),
            min(len(old), len(new)),
        )
        shown = new[first] if first < len(new) else "(the page is longer than the table)"
        pytest.fail(
            f"docs/reliability.md is stale (line {first + 1}: {shown[:200]!r}); "
            "regenerate it with: python scripts/docs/reliability_page.py"
        )
