"""The human side's runs behind ``snap-behav import`` and ``snap-behav synth-humans``.

:func:`import_humans` reads human logs through a column mapping (or MAGELLAN participant
files), validates them against the plan, refuses an import that keeps nothing or quarantines
too much, and writes the trajectories table with its trials, report and quarantine files.
:func:`synth_humans` writes a labelled SYNTHETIC cohort of the human-like wayfinding model
(:mod:`snap_behav.humans.synthetic`, not the SNAP agent) with a named parameter set.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from snap_behav.errors import UsageError
from snap_behav.humans.clean import CleaningConfig
from snap_behav.humans.importer import ImportResult
from snap_behav.io.checks import ON_ERROR_DEFAULT

__all__ = ["import_humans", "synth_humans"]


def import_humans(files: Sequence[str | Path], out: str | Path, *, source: str = "logs",
                  layout: str | None = None, mapping: str | None = None,
                  on_error: str = ON_ERROR_DEFAULT, cleaning: CleaningConfig | None = None,
                  max_speed: float | None = None, wall_tolerance: float | None = None,
                  block_m: float = 100.0, max_quarantined: float = 0.5,
                  ) -> tuple[ImportResult, dict[str, Path]]:
    """Import human trajectories and write them (nothing is written when the import fails).

    Parameters
    ----------
    files
        Log files or glob patterns (``source="magellan"``: participant JSON files, default
        the four shipped).
    out
        The trajectories table (``.parquet``) or a dataset folder
        (:func:`~snap_behav.humans.importer.write_import`).
    source
        ``"logs"`` (through a column mapping) or ``"magellan"``.
    layout
        The plan (a shipped name, file or folder; required for logs); for MAGELLAN the towns
        folder (default the shipped towns).
    mapping
        The column-mapping file or preset name (logs).
    on_error
        ``"raise"`` or ``"quarantine"``.
    cleaning
        :class:`~snap_behav.humans.clean.CleaningConfig` (default: none).
    max_speed, wall_tolerance
        The validator's teleport threshold (m/s) and wall tolerance (m) (default: the
        mapping's or the validator's).
    block_m
        MAGELLAN: metres per city block (recorded in the table's metadata).
    max_quarantined
        Refuse the import when more than this share of the rows read is quarantined.

    Returns
    -------
    result, paths
        The :class:`~snap_behav.humans.importer.ImportResult` and the written files.

    Raises
    ------
    UsageError
        An unknown ``source``, no files or no layout for logs.
    InputError
        A bad row (``on_error="raise"``), no row kept, or too large a quarantined share.

    Examples
    --------
    >>> from snap_behav.study.humans import import_humans
    >>> result, paths = import_humans([], "magellan.parquet", source="magellan")  # doctest: +SKIP
    >>> paths["samples"]  # doctest: +SKIP
    PosixPath('magellan.parquet')
    """
    from snap_behav.humans.importer import (
        require_kept_rows,
        require_quarantine_share,
        write_import,
    )

    cleaning = cleaning or CleaningConfig()
    if source == "magellan":
        from snap_behav.humans.magellan import import_magellan

        result = import_magellan(list(files), towns=layout, block_m=block_m, on_error=on_error,
                                 cleaning=cleaning, max_speed=max_speed,
                                 wall_tolerance=wall_tolerance)
    elif source == "logs":
        from snap_behav.catalog import load_venue
        from snap_behav.humans.importer import import_logs
        from snap_behav.humans.mapping import load_mapping
        from snap_behav.humans.validate import ValidationConfig

        if not files:
            raise UsageError("give the log files (or quoted glob patterns) to import; only "
                             "--source magellan has shipped defaults")
        if layout is None:
            raise UsageError("--layout is required (a shipped name, a layout file or a folder)")
        venue = load_venue(layout)
        m = load_mapping(mapping)
        cfg = ValidationConfig.from_mapping(m, max_speed=max_speed, wall_tolerance=wall_tolerance)
        result = import_logs(list(files), venue, m, on_error=on_error, config=cfg,
                             cleaning=cleaning)
    else:
        raise UsageError(f"--source must be 'logs' or 'magellan', got {source!r}")
    require_kept_rows(result)
    require_quarantine_share(result, max_quarantined)  # before anything is written
    paths = write_import(result, out, extra_metadata={"magellan_block_m": block_m}
                         if source == "magellan" else None)
    return result, paths


def synth_humans(layout: str, out: str | Path, *, n: int = 27, seed: int = 0,
                 tasks: str | None = None, rate_hz: float = 10.0,
                 params: str = "indoor") -> tuple[Path, str]:
    """Write a labelled SYNTHETIC cohort of the human-like model on ``layout``.

    Parameters
    ----------
    layout
        A shipped layout name, file or folder (recorded as given).
    out
        The trajectories table (``.parquet``).
    n
        Participants.
    seed
        The seed (same seed, same bytes).
    tasks
        Comma-separated task ids (default: all).
    rate_hz
        Logging rate of the synthetic VR log.
    params
        A parameter set (:func:`~snap_behav.study.humanfit.load_params`: ``indoor``,
        ``fitted-magellan`` or a ``fit-humans`` JSON file).

    Returns
    -------
    path, name
        The written table and the parameter set's name.

    Examples
    --------
    >>> from snap_behav.study.humans import synth_humans
    >>> synth_humans("fourroom", "synth.parquet", n=2, seed=1)  # doctest: +SKIP
    (PosixPath('synth.parquet'), 'indoor')
    """
    from snap_behav.catalog import load_venue
    from snap_behav.humans.synthetic import SynthConfig, write_cohort
    from snap_behav.study.humanfit import config_with, load_params

    name, fitted = load_params(params)
    venue = load_venue(layout)
    cfg = config_with(fitted, SynthConfig(rate_hz=rate_hz))
    path = write_cohort(venue, out, n=n, seed=seed, tasks=tasks, config=cfg, layout_spec=layout,
                        parameter_set=name)
    return Path(path), name
