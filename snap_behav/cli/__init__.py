"""The ``snap-behav`` command line: one Typer app, one module per command group.

Errors from bad input or usage (:class:`snap_behav.errors.SnapBehavError`) are printed as one line
on stderr and exit with code 1, without a traceback.
"""

from __future__ import annotations

import importlib
import logging
import sys

import typer

from snap_behav.cli.app import app
from snap_behav.errors import SnapBehavError

# Each module registers its commands on ``app`` when imported.
COMMAND_MODULES = (
    "layouts",
    "subgoals",
    "humans",
    "analyze",
    "agent",
    "compare",
)


def _register() -> None:
    for name in COMMAND_MODULES:
        importlib.import_module(f"snap_behav.cli.{name}")


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    _register()
    try:
        app(args=argv, standalone_mode=False)
    except SnapBehavError as exc:
        typer.echo(f"error: {exc}", err=True)
        return 1
    except typer.Abort:
        typer.echo("aborted", err=True)
        return 1
    except (typer.BadParameter, typer.Exit) as exc:  # pragma: no cover - click handles most
        if isinstance(exc, typer.Exit):
            return exc.exit_code
        typer.echo(f"error: {exc}", err=True)
        return 1
    except Exception as exc:  # click usage errors
        try:
            import click
        except ImportError:  # recent typer vendors click as typer._click
            from typer import _click as click

        if isinstance(exc, click.ClickException):
            typer.echo(f"error: {exc.format_message()}", err=True)
            return 1
        exit_type = getattr(getattr(click, "exceptions", None), "Exit", None)
        if exit_type is not None and isinstance(exc, exit_type):
            return exc.exit_code
        raise
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
