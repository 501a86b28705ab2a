"""The Typer application object shared by the command modules."""

from __future__ import annotations

import inspect

import typer


def _help_without_emoji() -> None:
    """Show help texts as written: typer renders them with rich, which turns an emoji code
    between two colons into a picture (``magellan:A:10`` became ``magellan🅰10``,
    ``gen:office:7`` an office building). Rich markup has no escape for emoji codes, so typer's
    text builder is wrapped to build its text with ``emoji=False`` (markup is kept)."""
    try:
        from typer import rich_utils
    except ImportError:  # typer without rich: plain click help, no emoji
        return
    make = getattr(rich_utils, "_make_rich_text", None)
    if make is None or getattr(make, "no_emoji", False):
        return

    def make_rich_text(*, text: str, style: str = "", markup_mode: str):  # noqa: ANN202
        if markup_mode == "rich" and not rich_utils._has_ansi_character(text):
            return rich_utils.highlighter(rich_utils.Text.from_markup(
                inspect.cleandoc(text), style=style, emoji=False))
        return make(text=text, style=style, markup_mode=markup_mode)

    make_rich_text.no_emoji = True  # type: ignore[attr-defined]
    rich_utils._make_rich_text = make_rich_text


_help_without_emoji()

app = typer.Typer(
    name="snap-behav",
    help="Compare how people and the SNAP agent find their way through buildings.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
