"""The ``snap-behav`` command line: one Typer app, one module per command group.

Errors from bad input or usage (:class:`snap_behav.errors.SnapBehavError`) are printed as one line
on stderr and exit with code 1, without a traceback.
"""

from __future__ import annotations

import importlib
import logging
import os
import sys
import traceback
import warnings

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
    "likeness",
    "fit",
    "section4",
    "sweep",
)


def _register() -> None:
    for name in COMMAND_MODULES:
        importlib.import_module(f"snap_behav.cli.{name}")


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point.

    Bad input or usage (:class:`SnapBehavError`): one line on stderr, exit 1. Any other
    exception is an internal error: one line naming the command and the advice to report it,
    exit 2; the traceback is printed only with ``--debug`` (anywhere on the command line) or
    ``SNAP_BEHAV_DEBUG=1``.
    """
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    _register()
    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args or os.environ.get("SNAP_BEHAV_DEBUG") == "1"
    args = [a for a in args if a != "--debug"]
    try:
        with warnings.catch_warnings():
            # numpy / pandas RuntimeWarnings must not print lines before a one-line refusal
            warnings.simplefilter("ignore", RuntimeWarning)
            return _run(args)
    except SnapBehavError as exc:
        typer.echo(f"error: {_one_line(exc)}", err=True)
        return 1
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as exc:  # noqa: BLE001 - the one top-level handler of internal errors
        if debug:
            traceback.print_exc()
        typer.echo(f"internal error in {_command(args)}: {type(exc).__name__}: "
                   f"{_one_line(exc)[:300]}; this is a bug in snap-behav, please report it "
                   "with the command and input (rerun with --debug for the traceback)",
                   err=True)
        return 2


def _command(args: list[str]) -> str:
    words = [a for a in args if not a.startswith("-")][:1]
    return "snap-behav " + (words[0] if words else "")


def _click_modules() -> list:
    """The click modules typer may raise from: its vendored copy and/or the click package."""
    mods = []
    try:
        from typer import _click
        mods.append(_click)
    except ImportError:
        pass
    try:
        import click
        mods.append(click)
    except ImportError:
        pass
    return mods


def _run(argv: list[str]) -> int:
    try:
        rv = app(args=argv, standalone_mode=False)
    except SnapBehavError:
        raise
    except typer.Abort:
        typer.echo("aborted", err=True)
        return 1
    except (typer.BadParameter, typer.Exit) as exc:  # pragma: no cover - click handles most
        if isinstance(exc, typer.Exit):
            return exc.exit_code
        typer.echo(f"error: {exc}", err=True)
        return 1
    except Exception as exc:  # click usage errors
        # recent typer vendors click as typer._click; a separate click may be installed too
        # (dask's distributed needs it): typer raises its own
        for click in _click_modules():
            if isinstance(exc, click.ClickException):
                typer.echo(f"error: {exc.format_message()}", err=True)
                return 1
            exit_type = getattr(getattr(click, "exceptions", None), "Exit", None)
            if exit_type is not None and isinstance(exc, exit_type):
                return exc.exit_code
        raise
    if isinstance(rv, int) and not isinstance(rv, bool) and rv:
        # typer turns Ctrl-C into Exit(130) and, outside standalone mode, returns the code
        typer.echo("interrupted" if rv == 130 else f"exit code {rv}", err=True)
        return rv
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
