"""Command-line options shared by the commands that run on either engine (issue 16).

One definition of ``--engine``, ``--scheduler`` and ``--workers`` for ``analyze``, ``simulate``,
``evaluate`` and ``sweep`` (typer only reads an option's metadata, so one instance serves every
command that names it).
"""

from __future__ import annotations

import typer

ENGINE = typer.Option("local", "--engine", help="local (this process) or dask")
SCHEDULER = typer.Option(None, "--scheduler",
                         help="--engine dask: address of a running scheduler "
                              "(default: a LocalCluster on this machine)")
WORKERS = typer.Option(2, "--workers", help="--engine dask: LocalCluster workers")
