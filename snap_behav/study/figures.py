"""The figures of an analysis run: the study asks :mod:`snap_behav.plots` for them.

:mod:`snap_behav.analysis` computes and writes the trials table and the tables only; the runs
(``compare``, ``reproduce``, ``analyze``) draw the figures here from the samples and the
analysis result, with the analysis's own settings (``AnalysisConfig.figures``, ``formats`` and
``seed``, the plot jitter's).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from snap_behav.catalog import Venue
from snap_behav.io.safe import safe_child


def write_figures(samples: pd.DataFrame, venues: Mapping[str, Venue], res: Any,
                  folder: str | Path, config: Any) -> dict[str, Path]:
    """Draw the trajectory, distribution and departure figures of an analysis and save them.

    Parameters
    ----------
    samples
        The trajectories the figures draw (all trials, or the subset the dask engine gathers).
    venues
        ``layout id -> Venue`` for every layout of ``res.trials``.
    res
        The :class:`~snap_behav.analysis.pipeline.AnalysisResult`; each saved file is added to
        ``res.files`` as ``<figure>.<fmt>``.
    folder
        The run's ``figures/`` folder.
    config
        The :class:`~snap_behav.analysis.pipeline.AnalysisConfig` (``metrics`` for the A*
        references, ``seed`` for the jitter, ``formats``).

    Returns
    -------
    dict
        ``<figure>.<fmt> -> path`` of the files written.

    Examples
    --------
    >>> res = run_analysis(samples, venues, out, config)            # doctest: +SKIP
    >>> write_figures(samples, venues, res, out / "figures", config)  # doctest: +SKIP
    """
    import matplotlib.pyplot as plt

    from snap_behav.analysis.metrics import reference_paths
    from snap_behav.plots.base import save_figure
    from snap_behav.plots.departures import departure_figure
    from snap_behav.plots.distributions import distribution_figure
    from snap_behav.plots.trajectories import trajectory_figure

    folder = Path(folder)
    written: dict[str, Path] = {}
    refs = reference_paths(res.trials, venues, config.metrics)
    for layout in sorted(res.trials["layout"].unique()):
        venue = venues[layout]
        figs = {f"trajectories_{layout}": trajectory_figure(samples, venue, references=refs),
                f"distributions_{layout}": distribution_figure(
                    res.trials, layout=layout, seed=config.seed,
                    stand_in=bool(venue.layout.approximation))}
        if (res.trials.loc[res.trials.layout == layout, "source"] == "human").any():
            figs[f"departures_{layout}"] = departure_figure(res.trials, venue, references=refs)
        for name, fig in figs.items():
            try:
                for fmt in config.formats:
                    # figure names carry layout ids: the same safe-name rule as the tables
                    written[f"{name}.{fmt}"] = save_figure(
                        fig, safe_child(folder, name, suffix=f".{fmt}"))
            finally:
                plt.close(fig)
    res.files.update(written)
    return written


def analyse_and_draw(samples: pd.DataFrame, venues: Mapping[str, Venue], out_dir: str | Path,
                     config: Any, *, provenance: Sequence[str] = ()) -> Any:
    """:func:`snap_behav.analysis.pipeline.run_analysis` (trials and tables), then, with
    ``config.figures``, :func:`write_figures` into ``out_dir/figures``: the analysis step of
    ``compare`` and ``reproduce``.

    Examples
    --------
    >>> from snap_behav.analysis.pipeline import AnalysisConfig
    >>> cfg = AnalysisConfig()
    >>> res = analyse_and_draw(samples, {"deepmind": venue}, "out/", cfg)  # doctest: +SKIP
    """
    from snap_behav.analysis.pipeline import run_analysis

    res = run_analysis(samples, venues, out_dir, config, provenance=provenance)
    if config.figures:
        write_figures(samples, venues, res, Path(out_dir) / "figures", config)
    return res
