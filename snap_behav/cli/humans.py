"""``snap-behav import`` (human logs, MAGELLAN) and ``snap-behav synth-humans``."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from snap_behav.cli.app import app
from snap_behav.errors import UsageError
from snap_behav.io.checks import ON_ERROR_DEFAULT, check_on_error, option


@app.command("import")
def import_command(
    files: list[str] | None = typer.Argument(None, help="log files or glob patterns (quote "
                                             "globs); --source magellan: participant JSON "
                                             "files (default: the four shipped)"),
    layout: str | None = typer.Option(None, "--layout", help="shipped layout name, file or folder "
                                      "(magellan: the towns folder; default the shipped towns)"),
    mapping: str | None = typer.Option(None, "--mapping", help="column-mapping file (YAML/JSON) "
                                       "or preset name (unity)"),
    source: str = typer.Option("logs", "--source", help="logs (CSV/TSV/Parquet/JSONL through a "
                               "column mapping, whose 'format' key is the file format) or "
                               "magellan (MAGELLAN participant files)"),
    old_format: str | None = typer.Option(None, "--format", hidden=True,
                                          help="old name of --source"),
    on_error: str = typer.Option(ON_ERROR_DEFAULT, "--on-error",
                                 help="raise (stop at the first bad row) | quarantine (set bad "
                                      "rows aside in OUT.quarantine.csv and go on)"),
    out: Path = typer.Option(..., "--out", help="output trajectories table (.parquet), or a "
                                                "folder: a partitioned dataset"),
    max_speed: float | None = typer.Option(None, "--max-speed", help="teleport threshold, m/s"),
    wall_tolerance: float | None = typer.Option(None, "--wall-tolerance", help="metres"),
    resample_hz: float | None = typer.Option(None, "--resample-hz", help="clean: resample rate"),
    smooth_s: float | None = typer.Option(None, "--smooth-s", help="clean: Savitzky-Golay "
                                          "window, seconds"),
    trim_at_goal: bool = typer.Option(False, "--trim-at-goal", help="clean: cut at goal arrival"),
    block_m: float = typer.Option(100.0, "--block-m", help="magellan: metres per city block"),
    max_quarantined: float = typer.Option(
        0.5, "--max-quarantined-share",
        help="refuse the import (exit 1, nothing written) when more than this share of the rows "
             "read is quarantined (a wrong unit or transform sets nearly all aside); 1: no "
             "limit"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="print nothing but errors"),
) -> None:
    """Import human trajectory logs into a validated trajectories table plus a report.

    Writes OUT.parquet, OUT.trials.parquet, OUT.report.json, OUT.report.txt and (if rows were
    set aside) OUT.quarantine.csv. With --on-error raise the first problem is printed as one line
    (file, row, column, expectation), the exit code is 1 and no output file is left. An import
    that quarantines more than --max-quarantined-share of its rows (default half) is refused
    the same way.

    Examples: snap-behav import 'logs/*.csv' --layout deepmind --mapping unity --out h.parquet

    snap-behav import --source magellan --out magellan.parquet   (the four shipped participants)

    snap-behav import 'logs/*.csv' --layout deepmind --mapping unity --out h/   (a dataset folder)
    """
    from snap_behav.humans.clean import CleaningConfig
    from snap_behav.humans.importer import side_paths, summary_text
    from snap_behav.io.safe import check_file_target
    from snap_behav.study.humans import import_humans

    if old_format is not None:
        if source != "logs" and source != old_format:
            raise UsageError(f"--format {old_format} and --source {source} disagree; give "
                             "--source only")
        typer.echo("warning: --format is now --source (the mapping's 'format' key names the "
                   "file format)", err=True)
        source = old_format
    check_on_error(on_error)
    files = list(files or [])
    from snap_behav.errors import UnsafePathError
    from snap_behav.io.safe import check_folder_target

    if not out.name.endswith(".parquet"):  # a folder name: a partitioned dataset (issue 16)
        try:
            check_folder_target(out)
        except UnsafePathError as exc:
            raise UsageError(f"--out must name a .parquet file or a dataset folder: {exc}"
                             ) from exc
    max_speed = option(max_speed, "--max-speed", positive=True, maximum=1e6)
    wall_tolerance = option(wall_tolerance, "--wall-tolerance", minimum=0.0, maximum=1e3)
    resample_hz = option(resample_hz, "--resample-hz", positive=True,
                         maximum=CleaningConfig.MAX_HZ)
    smooth_s = option(smooth_s, "--smooth-s", positive=True, maximum=3600.0)
    block_m = option(block_m, "--block-m", positive=True, maximum=1e4)
    max_quarantined = option(max_quarantined, "--max-quarantined-share", minimum=0.0,
                             maximum=1.0)
    for name, path in side_paths(out).items():  # refuse a device, folder or symlink first
        if out.name.endswith(".parquet") or name not in ("samples", "trials"):
            check_file_target(path)
    cleaning = CleaningConfig(resample_hz=resample_hz, smooth_window_s=smooth_s,
                              trim_at_goal=trim_at_goal)
    result, paths = import_humans(files, out, source=source, layout=layout, mapping=mapping,
                                  on_error=on_error, cleaning=cleaning, max_speed=max_speed,
                                  wall_tolerance=wall_tolerance, block_m=block_m,
                                  max_quarantined=max_quarantined)
    for hint in result.report.get("hints", []):
        typer.echo(f"warning: {hint}", err=True)
    if quiet:
        return
    sys.stdout.write(summary_text(result.report))
    typer.echo(f"wrote {paths['samples']} and its trials, report and "
               f"{'quarantine' if len(result.quarantine) else 'no quarantine'} files")


@app.command("synth-humans")
def synth_humans_command(
    layout: str = typer.Option(..., "--layout", help="shipped layout name, file or folder"),
    n: int = typer.Option(27, "--n", help="participants (the paper analysed 27)"),
    seed: int = typer.Option(0, "--seed", help="random seed (same seed, same bytes)"),
    tasks: str | None = typer.Option(None, "--tasks", help="comma-separated task ids (all)"),
    rate_hz: float = typer.Option(10.0, "--rate-hz", help="logging rate of the synthetic VR log"),
    params: str = typer.Option("indoor", "--params", help="parameter set: indoor (the stated "
                               "defaults), fitted-magellan (route noise, wrong-turn rate and "
                               "ability spread fitted to MAGELLAN drivers; speed and doors "
                               "indoor) or a fit-humans JSON file"),
    out: Path = typer.Option(..., "--out", help="output trajectories table (.parquet)"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="print nothing but errors"),
) -> None:
    """Generate a labelled SYNTHETIC cohort (human-like wayfinding model, not the SNAP agent).

    Example: snap-behav synth-humans --layout deepmind --n 27 --seed 1 --out synth.parquet
    """
    from snap_behav.io.safe import check_file_target
    from snap_behav.study.humans import synth_humans

    if n < 1:
        raise UsageError(f"--n must be at least 1, got {n}")
    if not out.name.endswith(".parquet"):
        raise UsageError(f"--out must name a .parquet file, got '{out}'")
    rate_hz = option(rate_hz, "--rate-hz", positive=True, maximum=1000.0)
    check_file_target(out)
    path, name = synth_humans(layout, out, n=n, seed=seed, tasks=tasks, rate_hz=rate_hz,
                              params=params)
    if not quiet:
        typer.echo(f"wrote {path} (synthetic cohort: {n} participants, seed {seed}, "
                   f"parameter set {name})")
