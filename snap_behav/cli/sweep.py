"""``snap-behav sweep SWEEP.yaml``: plans x tasks x seeds x agent settings on either engine."""

from __future__ import annotations

from pathlib import Path

import typer

from snap_behav.cli.app import app
from snap_behav.cli.options import ENGINE, SCHEDULER, WORKERS


@app.command("sweep")
def sweep(
    file: Path = typer.Argument(..., help="sweep file (YAML): plans, tasks, seeds, n, agents",
                                exists=True, dir_okay=False),
    out: Path = typer.Option(..., "--out", help="output folder"),
    engine: str = ENGINE,
    scheduler: str | None = SCHEDULER,
    workers: int = WORKERS,
    resume: bool = typer.Option(False, "--resume",
                                help="continue an interrupted run from OUT.partial/"),
    quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
) -> None:
    """Run agent settings on plans x tasks x seeds (one work unit per task: all its agents in
    one batch) and write OUT/trajectories/ (a dataset), OUT/trials.parquet, OUT/summary.csv and
    OUT/sweep.json. Same file and seeds, same bytes, under --engine local and dask.

    Example:  snap-behav sweep sweep.yaml --out runs/sweep
    Example:  snap-behav sweep sweep.yaml --engine dask --scheduler tcp://head:8786 --out s/
    """
    from snap_behav.io.safe import check_folder_target
    from snap_behav.study.engine import EngineConfig
    from snap_behav.study.evaluate import summary_table
    from snap_behav.study.sweep import load_sweep, run_sweep

    check_folder_target(out)
    ecfg = EngineConfig(engine=engine, scheduler=scheduler, workers=workers,
                        progress=not quiet, resume=resume)
    sw = load_sweep(file)
    trials, _ = run_sweep(sw, out, ecfg)
    if not quiet:
        typer.echo(summary_table(trials, by=("agent", "kind")).to_string(index=False))
    typer.echo(f"wrote {out} ({len(trials)} trials)")
