"""docs/cli.md's generated option tables match the click commands (CI fails when stale)."""

from __future__ import annotations

from pathlib import Path

import click

from ftarm.cli import cli
from ftarm.cli.reference import BEGIN, END, command_table, main, render

PAGE = Path(__file__).resolve().parents[2] / "docs" / "cli.md"


def test_docs_cli_option_tables_are_fresh() -> None:
    text = PAGE.read_text(encoding="utf-8")
    assert BEGIN in text and END in text
    assert render(text, cli) == text, "run: python -m ftarm.cli.reference docs/cli.md"
    assert main(["--check", str(PAGE)]) == 0


def test_every_command_and_option_is_in_the_tables() -> None:
    text = PAGE.read_text(encoding="utf-8")
    ctx = click.Context(cli)
    for name in cli.list_commands(ctx):
        command = cli.get_command(ctx, name)
        assert command is not None
        assert f"### `ftarm {name}`" in text
        for param in command.params:
            if isinstance(param, click.Option) and param.name != "help":
                # a hidden option only explains a refusal (limits --lock-range): not listed
                listed = f"`{param.opts[0]}`" in command_table(name, command)
                assert listed != param.hidden, (name, param.opts[0])


def test_a_stale_page_is_caught(tmp_path: Path) -> None:
    stale = tmp_path / "cli.md"
    stale.write_text(PAGE.read_text(encoding="utf-8").replace("`--effort`", "`--budget`"))
    assert main(["--check", str(stale)]) == 1
    assert main([str(stale)]) == 0 and main(["--check", str(stale)]) == 0
