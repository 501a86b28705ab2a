"""Help texts are shown as written (stranger check s8, item 6).

Typer renders help with rich, and rich turns an emoji code between two colons into a picture:
``magellan:A:10`` became ``magellan🅰10`` and ``gen:office:7`` an office building.
"""

from __future__ import annotations

import re

import pytest

from snap_behav.cli import main
from tests.test_cli_compare import _commands


def _flat(text: str) -> str:
    """The help with rich's box characters and line breaks removed (an option's help wraps)."""
    return re.sub(r"[\s\u2500-\u257f]+", " ", text)


def _pictures(text: str) -> list[str]:
    return [c for c in text if 0x1F000 <= ord(c) <= 0x1FAFF or 0x2600 <= ord(c) <= 0x27BF]


def test_compare_help_keeps_the_magellan_town_spec(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")
    assert main(["compare", "--help"]) == 0
    text = capsys.readouterr().out
    assert _pictures(text) == []
    assert "magellan:A:10 = town A at 10 m per block" in _flat(text)


@pytest.mark.parametrize("cmd", _commands(), ids=lambda c: " ".join(c))
def test_no_help_text_turns_into_pictures(cmd, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")
    assert main([*cmd, "--help"]) == 0
    assert _pictures(capsys.readouterr().out) == []
