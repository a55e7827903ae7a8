"""The `bt-gasket` entry point itself: every command is offered, and a broken one surfaces."""

from __future__ import annotations

import pytest

from bt_gasket import cli


def test_every_command_is_offered() -> None:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == set(cli.COMMANDS)


def test_a_command_whose_module_is_missing_is_an_error_not_a_silent_gap(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cli, "COMMANDS", (*cli.COMMANDS, "no_such_command"))
    with pytest.raises(ModuleNotFoundError, match="no_such_command"):
        cli.build_parser()
