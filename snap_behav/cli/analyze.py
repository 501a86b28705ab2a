"""``snap-behav analyze``: per-trial metrics, Tables 2-3, rates, statistics and figures."""

from __future__ import annotations

import logging
from pathlib import Path

import typer

from snap_behav.cli.app import app
from snap_behav.cli.caps import capped
from snap_behav.cli.options import ENGINE, SCHEDULER, WORKERS

log = logging.getLogger(__name__)


@app.command("analyze")
@capped("analysis")
def analyze(
    files: list[Path] = typer.Argument(..., help="trajectories tables (.parquet files or "
                                                 "dataset folders), humans and/or agents",
                                       exists=True),
    out: Path = typer.Option(..., "--out", help="output folder"),
    layout: list[str] = typer.Option(
        [], "--layout", help="layout (shipped name, file or folder, magellan:A[:BLOCK_M]) of "
                             "the trials; repeat for several; default: the shipped layouts "
                             "and MAGELLAN towns the tables name"),
    tasks: str | None = typer.Option(None, "--tasks", help="comma-separated task ids (default "
                                                            "all)"),
    tolerance: float = typer.Option(1.0, "--tolerance", help="A* overlap tolerance (m)"),
    step: float = typer.Option(0.25, "--step", help="arc resampling step of the overlap (m)"),
    similarity: bool = typer.Option(True, "--similarity/--no-similarity",
                                    help="Frechet / DTW / Hausdorff to A* and between sources"),
    similarity_step: float = typer.Option(1.0, "--similarity-step",
                                          help="resampling step of the similarity measures (m)"),
    figures: bool = typer.Option(True, "--figures/--no-figures", help="draw figures"),
    formats: str = typer.Option("png,svg,pdf", "--formats", help="figure formats"),
    n_boot: int = typer.Option(10_000, "--n-boot", help="bootstrap resamples"),
    seed: int = typer.Option(0, "--seed", help="seed of the bootstrap, pair sampling, jitter"),
    quiet: bool = typer.Option(False, "--quiet", help="print nothing but errors"),
    max_cells: int = typer.Option(
        4_000_000, "--max-cells",
        help="largest grid of a layout, in cells (a larger plan is refused before any grid)"),
    engine: str = ENGINE,
    scheduler: str | None = SCHEDULER,
    workers: int = WORKERS,
    unit_trials: int = typer.Option(5000, "--unit-trials",
                                    help="trials per work unit of a single .parquet table (a "
                                         "dataset's units are its files)"),
    resume: bool = typer.Option(False, "--resume",
                                help="continue an interrupted run from OUT.partial/"),
) -> None:
    """Analyse trajectories: DIR/trials.parquet, DIR/tables/ (csv, md, tex), DIR/figures/.

    The per-trial metrics run over work units (files of at most --unit-trials trials) on this
    process or a Dask cluster (--engine dask), with the same outputs byte for byte; figures draw
    at most 200 trials per layout, task and source.

    Example: snap-behav analyze --layout deepmind humans.parquet agents.parquet --out out/
    Example: snap-behav analyze big-dataset/ --engine dask --scheduler tcp://head:8786 --out a/
    """
    from snap_behav.analysis.metrics import MetricsConfig
    from snap_behav.analysis.pipeline import AnalysisConfig
    from snap_behav.errors import UsageError
    from snap_behav.io.checks import option
    from snap_behav.io.safe import check_folder_target

    fmts = tuple(f.strip().lower() for f in formats.split(",") if f.strip())
    bad = [f for f in fmts if f not in ("png", "svg", "pdf")]
    if bad:
        raise UsageError(f"--formats: expected png, svg or pdf, got {bad}")
    tolerance = option(tolerance, "--tolerance", positive=True, maximum=1e3)
    step = option(step, "--step", positive=True, maximum=1e3)
    similarity_step = option(similarity_step, "--similarity-step", positive=True, maximum=1e3)
    n_boot = int(option(n_boot, "--n-boot", minimum=1, maximum=1e7))
    from snap_behav.study.analyze import analyse_units, analysis_venues
    from snap_behav.study.engine import EngineConfig
    from snap_behav.study.kernels import plan_analysis

    check_folder_target(out)
    ecfg = EngineConfig(engine=engine, scheduler=scheduler, workers=workers,
                        progress=not quiet, resume=resume)
    wanted = [t.strip() for t in tasks.split(",") if t.strip()] if tasks else None
    inputs = plan_analysis(files, None, unit_trials)
    if not inputs.units:
        raise UsageError(f"{', '.join(str(f) for f in files)}: the tables hold no sample rows "
                         "(nothing to analyse)")
    venues = analysis_venues(layout, inputs)
    if wanted:
        inputs = plan_analysis(files, wanted, unit_trials)
        if not inputs.units:
            raise UsageError(f"--tasks {tasks}: no trials of those tasks in the tables")
    config = AnalysisConfig(
        metrics=MetricsConfig(overlap_tolerance=tolerance, resample_step=step),
        similarity=similarity, similarity_step=similarity_step, n_boot=n_boot, seed=seed,
        figures=figures, formats=fmts)
    # the folder appears whole when the analysis is done and replaces an earlier run's whole,
    # so no table or figure of that run is left beside the new ones
    try:
        res = analyse_units(inputs, venues, out, config, engine=ecfg,
                            provenance=[str(f) for f in files],
                            fingerprint={"tasks": wanted, "unit_trials": unit_trials})
    except UsageError as exc:
        if wanted and "hold no trials" in str(exc):
            raise UsageError(f"--tasks {tasks}: no trials of those tasks in the tables") from None
        raise
    shown = res.files
    if not quiet:
        n = len(res.trials)
        flag = " (SYNTHETIC data)" if res.synthetic else ""
        typer.echo(f"{n} trials analysed{flag}; wrote {len(res.files)} files under {out}")
        for key in ("table2_path_length.md", "table3_astar_overlap.md", "rates.md"):
            if key in res.files:
                typer.echo(f"  {shown[key]}")
        line = ratio_line(res.trials)
        if line:
            typer.echo(line)


def ratio_line(trials) -> str | None:
    """``median path / shortest (excess ratio): deepmind agent 1.02 (n 40), ...`` from the
    analysis's trials table (None without ``excess_ratio``)."""
    if trials is None or "excess_ratio" not in trials.columns or not len(trials):
        return None
    med = (trials.dropna(subset=["excess_ratio"])
           .groupby(["layout", "source"], sort=True)["excess_ratio"].agg(["median", "size"]))
    if not len(med):
        return None
    parts = [f"{lay} {src} {row['median']:.3f} (n {int(row['size'])})"
             for (lay, src), row in med.iterrows()]
    return "median path / shortest (excess ratio): " + ", ".join(parts)
