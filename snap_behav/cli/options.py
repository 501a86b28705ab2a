"""Command-line options shared by the commands that run on either engine (issue 16).

One definition of ``--engine``, ``--scheduler`` and ``--workers`` for ``analyze``, ``simulate``,
``evaluate`` and ``sweep`` (typer only reads an option's metadata, so one instance serves every
command that names it), and :func:`as_options`, which names the option of a setting that a
configuration dataclass refuses.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import typer

ENGINE = typer.Option("local", "--engine", help="local (this process) or dask")
SCHEDULER = typer.Option(None, "--scheduler",
                         help="--engine dask: address of a running scheduler "
                              "(default: a LocalCluster on this machine)")
WORKERS = typer.Option(2, "--workers", help="--engine dask: LocalCluster workers")


@contextlib.contextmanager
def as_options(**names: str) -> Iterator[None]:
    """Re-raise a :class:`~snap_behav.errors.ConfigError` of a configuration dataclass built
    inside the block as a :class:`~snap_behav.errors.UsageError` naming the command-line option
    the user typed (``names`` maps a field to it, e.g. ``ppo_steps="--ppo-steps"``; a field not
    named becomes ``--field-name``): the command only parses, the dataclass checks.

    Examples
    --------
    >>> from snap_behav.agent.incremental import IncrementalConfig
    >>> from snap_behav.cli.options import as_options
    >>> from snap_behav.errors import UsageError
    >>> try:
    ...     with as_options():
    ...         IncrementalConfig(ppo_steps=0)
    ... except UsageError as exc:
    ...     print(exc)
    --ppo-steps: ppo_steps must be at least 1, got 0
    """
    from snap_behav.errors import ConfigError, UsageError

    try:
        yield
    except ConfigError as exc:
        field = str(exc.field or "").split(".")[-1]
        option = names.get(field) or ("--" + field.replace("_", "-") if field else "")
        raise UsageError(f"{option}: {exc.detail}" if option else str(exc)) from None
